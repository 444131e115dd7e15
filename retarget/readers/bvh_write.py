"""BVH files from clips: :func:`format_bvh` (text), :func:`write_bvh` (a file, atomically) and
:func:`write_looped_bvh` (a long file made from a short one, written as it goes)."""

from __future__ import annotations

from pathlib import Path

from retarget.files import AtomicFile, atomic_write_text
from retarget.readers import textfile
from retarget.readers.bvh_clip import BvhClip
from retarget.readers.bvh_parse import is_motion_line, read_bvh


def format_bvh(clip: BvhClip, precision: int = 12) -> str:
    """BVH text for a clip (tab indentation, LF line ends, ``precision`` significant digits)."""
    fmt = f"{{:.{precision}g}}"
    children: dict[int, list[int]] = {}
    for j, joint in enumerate(clip.joints):
        children.setdefault(joint.parent, []).append(j)
    out = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        joint = clip.joints[j]
        pad = "\t" * depth
        off = " ".join(fmt.format(v) for v in joint.offset)
        if joint.end_site:
            out.extend([f"{pad}End Site", f"{pad}{{", f"{pad}\tOFFSET {off}", f"{pad}}}"])
            return
        out.append(f"{pad}{'ROOT' if joint.parent < 0 else 'JOINT'} {joint.name}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET {off}")
        out.append(f"{pad}\tCHANNELS {len(joint.channels)}" + "".join(f" {c}" for c in joint.channels))
        for c in children.get(j, []):
            emit(c, depth + 1)
        out.append(f"{pad}}}")

    for root in children.get(-1, []):
        emit(root, 0)
    out.append("MOTION")
    out.append(f"Frames: {clip.n_frames}")
    out.append(f"Frame Time: {clip.frame_time:.10g}")
    for row in clip.motion:
        out.append(" ".join(fmt.format(v) for v in row))
    return "\n".join(out) + "\n"


def write_bvh(path: str | Path, clip: BvhClip, precision: int = 12) -> Path:
    """Write a clip to ``path`` atomically (a temporary file in the same folder, then
    ``os.replace``). Returns the path."""
    path = Path(path)
    text = format_bvh(clip, precision)
    return atomic_write_text(path, text)


def write_looped_bvh(source: str | Path, path: str | Path, times: int) -> Path:
    """Write a BVH file ``times`` as long as ``source``: its frames played forwards, then backwards,
    alternately (continuous: the root returns along its path), with the same hierarchy and frame
    time. The frame lines are copied as text, so every value is the source's. Streamed: the memory
    is one copy of the source's frame lines; written atomically (temporary file, ``os.replace``).

    Args:
        source: a BVH file (parsed first, so a malformed one raises InputError).
        path: the output.
        times: repetitions, >= 1.
    """
    if int(times) < 1:
        raise ValueError(f"times must be >= 1, got {times}")
    read_bvh(source)                                  # checks the file
    lines = list(textfile.lines(source))
    motion_line = next(i for i, line in enumerate(lines) if is_motion_line(line))
    body = [line for line in lines[motion_line + 1:] if line.strip()]
    frames = body[2:]
    with AtomicFile(path) as out, out.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines[:motion_line]) + "\nMOTION\n")
        fh.write(f"Frames: {len(frames) * int(times)}\n{body[1].strip()}\n")
        forward = "\n".join(frames) + "\n"
        backward = "\n".join(frames[::-1]) + "\n"
        for i in range(int(times)):
            fh.write(forward if i % 2 == 0 else backward)
    return Path(path)
