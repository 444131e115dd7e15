"""Skeleton naming conventions: which source joint is each canonical segment.

A capture names its joints in the convention of the tool that made it. This module knows the
common ones and picks the right one from the joint names alone; anything else needs a user mapping
file.

Conventions (``Convention.name`` / ``Convention.variant``):

* ``cmu`` / ``bvh11`` -- CMU conversions by B. Hahne, 3ds Max release (LeftHip, LeftKnee,
  LeftAnkle, LeftToe, lowerback, Chest, Chest2, lowerneck, Neck, Head, LeftCollar, LeftShoulder,
  LeftElbow, LeftWrist, ...).
* ``cmu`` / ``motionbuilder`` -- the MotionBuilder release (fairmotion): LeftUpLeg, LeftLeg,
  LeftFoot, LeftToeBase, LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm,
  LeftForeArm, LeftHand, ...
* ``bandai`` -- Bandai-Namco research motion dataset (joint_Root, Hips, Spine, Chest, Neck, Head,
  Shoulder_L, UpperArm_L, LowerArm_L, Hand_L, UpperLeg_L, LowerLeg_L, Foot_L, Toes_L, ...).
* ``mixamo`` -- Adobe Mixamo rigs, ``mixamorig:`` namespace (any ``mixamorigN:`` is accepted).
* ``lafan1`` -- Ubisoft LAFAN1 (Hips, Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm,
  LeftForeArm, LeftHand, LeftUpLeg, LeftLeg, LeftFoot, LeftToe, ...); also un-namespaced Mixamo.
* ``xsens`` / ``bvh`` -- Xsens MVN BVH export (Hips, Chest..Chest4, Neck, Head, LeftCollar,
  LeftShoulder, LeftElbow, LeftWrist, LeftHip, LeftKnee, LeftAnkle, LeftToe).
* ``xsens`` / ``mvnx`` -- MVNX segment labels (Pelvis, L5, L3, T12, T8, Neck, Head, LeftShoulder,
  LeftUpperArm, LeftForeArm, LeftHand, LeftUpperLeg, LeftLowerLeg, LeftFoot, LeftToe).

Which joint is which segment (a segment's position is its proximal joint):

* pelvis: the hip-centre joint (Hips / Pelvis), never a floor-level root such as ``joint_Root``;
* chest: the spine joint from which ``chest -> neck`` spans the upper trunk (CMU ``Chest`` /
  ``Spine``, Bandai ``Chest``, Mixamo and LAFAN1 ``Spine2``, Xsens ``Chest4`` / ``T8``);
* neck: the neck base, at shoulder height (in both CMU releases the second neck joint, ``Neck`` /
  ``Neck1``, not ``lowerneck`` / ``Neck``);
* clavicle: the collar joint; upper_arm: the shoulder; forearm: the elbow; hand: the wrist;
  thigh: the hip; shank: the knee; foot: the ankle; toes: the ball of the foot.

Matching ignores case and any namespace prefix (``Character1:Hips`` matches ``Hips``); the Mixamo
convention requires its ``mixamorig`` namespace.

A user mapping file (YAML or JSON) is a dictionary ``{canonical_segment: source_joint_name}``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from retarget.errors import InputError
from retarget.motion import CANONICAL_SEGMENTS, REQUIRED_SEGMENTS

#: Segments a convention must find for automatic recognition: the trunk and all four limbs.
DETECTION_REQUIRED: tuple[str, ...] = (
    "pelvis", "chest",
    "left_upper_arm", "left_forearm", "left_hand", "right_upper_arm", "right_forearm", "right_hand",
    "left_thigh", "left_shank", "left_foot", "right_thigh", "right_shank", "right_foot",
)

_SIDES = (("left", "Left", "L", "_L"), ("right", "Right", "R", "_R"))


@dataclass(frozen=True)
class Convention:
    """One naming convention.

    Attributes:
        name: convention name (``"cmu"``, ``"bandai"``, ...); several variants may share it.
        variant: which variant of the convention.
        mapping: canonical segment -> candidate source joint names, best first.
        extra: other joint names typical of the convention (they only help recognition).
        namespace: a required namespace prefix (matched case-insensitively, digits ignored), or
            ``None`` when any namespace (or none) is accepted.
    """

    name: str
    variant: str
    mapping: Mapping[str, tuple[str, ...]]
    extra: tuple[str, ...] = ()
    namespace: str | None = None

    @property
    def all_names(self) -> tuple[str, ...]:
        names = [n for candidates in self.mapping.values() for n in candidates]
        return tuple(dict.fromkeys(names + list(self.extra)))


@dataclass(frozen=True)
class SkeletonMatch:
    """The outcome of matching a skeleton's joint names.

    Attributes:
        convention: convention name, or ``"mapping"`` for a user mapping file.
        variant: convention variant (or the mapping file's path).
        mapping: canonical segment -> the source joint name exactly as the file spells it, for the
            canonical segments found (in CANONICAL_SEGMENTS order).
        score: fraction of the convention's names present in the file (1.0 for a mapping file).
        unrecognised: source joint names that no canonical segment uses.
        namespaced: True when the convention's required namespace matched (strong evidence).
    """

    convention: str
    variant: str
    mapping: dict[str, str]
    score: float
    unrecognised: tuple[str, ...] = field(default=())
    namespaced: bool = False

    def rank(self) -> tuple[int, bool, float]:
        """Sort key: segments found, then a namespace match, then the score."""
        return (len(self.mapping), self.namespaced, self.score)


def _limbs(
    clavicle: str, upper_arm: str, forearm: str, hand: str,
    thigh: str, shank: str, foot: str, toes: str,
) -> dict[str, tuple[str, ...]]:
    """Limb entries for both sides from templates with ``{side}`` (Left/Right) or ``{s}`` (L/R)."""
    out: dict[str, tuple[str, ...]] = {}
    for side, Side, s, _s in _SIDES:
        for seg, template in (
            ("clavicle", clavicle), ("upper_arm", upper_arm), ("forearm", forearm), ("hand", hand),
            ("thigh", thigh), ("shank", shank), ("foot", foot), ("toes", toes),
        ):
            out[f"{side}_{seg}"] = tuple(t.format(side=Side, s=s) for t in template.split("|"))
    return out


def _sided(*templates: str) -> tuple[str, ...]:
    return tuple(t.format(side=Side, s=s) for t in templates for _, Side, s, _ in _SIDES)


CONVENTIONS: tuple[Convention, ...] = (
    Convention(
        "cmu", "bvh11",
        {"pelvis": ("Hips",), "chest": ("Chest",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("{side}Collar", "{side}Shoulder", "{side}Elbow", "{side}Wrist",
                  "{side}Hip", "{side}Knee", "{side}Ankle", "{side}Toe")},
        extra=("lowerback", "Chest2", "lowerneck", "LHipJoint", "RHipJoint", "lhand", "rhand",
               "LFingers", "RFingers", "LThumb", "RThumb"),
    ),
    Convention(
        "cmu", "motionbuilder",
        {"pelvis": ("Hips",), "chest": ("Spine",), "neck": ("Neck1",), "head": ("Head",),
         **_limbs("{side}Shoulder", "{side}Arm", "{side}ForeArm", "{side}Hand",
                  "{side}UpLeg", "{side}Leg", "{side}Foot", "{side}ToeBase")},
        extra=("LowerBack", "Spine1", "Neck", "LHipJoint", "RHipJoint", "LeftFingerBase",
               "RightFingerBase", "LFingers", "RFingers", "LThumb", "RThumb"),
    ),
    Convention(
        "bandai", "bandai",
        {"pelvis": ("Hips",), "chest": ("Chest",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("Shoulder_{s}", "UpperArm_{s}", "LowerArm_{s}", "Hand_{s}",
                  "UpperLeg_{s}", "LowerLeg_{s}", "Foot_{s}", "Toes_{s}")},
        extra=("joint_Root", "Spine"),
    ),
    Convention(
        "mixamo", "mixamo",
        {"pelvis": ("Hips",), "chest": ("Spine2",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("{side}Shoulder", "{side}Arm", "{side}ForeArm", "{side}Hand",
                  "{side}UpLeg", "{side}Leg", "{side}Foot", "{side}ToeBase")},
        extra=("Spine", "Spine1", "HeadTop_End", *_sided("{side}Toe_End", "{side}HandIndex1")),
        namespace="mixamorig",
    ),
    Convention(
        "lafan1", "lafan1",
        {"pelvis": ("Hips",), "chest": ("Spine2",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("{side}Shoulder", "{side}Arm", "{side}ForeArm", "{side}Hand",
                  "{side}UpLeg", "{side}Leg", "{side}Foot", "{side}Toe|{side}ToeBase")},
        extra=("Spine", "Spine1"),
    ),
    Convention(
        "xsens", "bvh",
        {"pelvis": ("Hips",), "chest": ("Chest4",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("{side}Collar", "{side}Shoulder", "{side}Elbow", "{side}Wrist",
                  "{side}Hip", "{side}Knee", "{side}Ankle", "{side}Toe")},
        extra=("Chest", "Chest2", "Chest3"),
    ),
    Convention(
        "xsens", "mvnx",
        {"pelvis": ("Pelvis",), "chest": ("T8",), "neck": ("Neck",), "head": ("Head",),
         **_limbs("{side}Shoulder", "{side}UpperArm", "{side}ForeArm", "{side}Hand",
                  "{side}UpperLeg", "{side}LowerLeg", "{side}Foot", "{side}Toe")},
        extra=("L5", "L3", "T12"),
    ),
)

#: Convention names, for option validation.
CONVENTION_NAMES: tuple[str, ...] = tuple(dict.fromkeys(c.name for c in CONVENTIONS))

_NAMESPACE = re.compile(r"^(?P<ns>.*):(?P<base>[^:]*)$")


def _split(name: str) -> tuple[str, str]:
    """(namespace, base name), both lower case, digits stripped from the namespace's end."""
    m = _NAMESPACE.match(name.strip())
    if m is None:
        return "", name.strip().lower()
    return re.sub(r"\d+$", "", m.group("ns").strip().lower()), m.group("base").strip().lower()


def _index(names: Iterable[str], namespace: str | None) -> dict[str, str]:
    """Lower-case base name -> source name, for the names a convention may use."""
    out: dict[str, str] = {}
    for name in names:
        ns, base = _split(name)
        if namespace is not None and ns != namespace:
            continue
        out.setdefault(base, name)
    return out


def match_convention(names: Sequence[str], convention: Convention) -> SkeletonMatch:
    """Match joint ``names`` against one convention (no requirement checks).

    Returns the segments found and the score (fraction of the convention's names present).
    """
    index = _index(names, convention.namespace)
    mapping: dict[str, str] = {}
    for seg in CANONICAL_SEGMENTS:
        for candidate in convention.mapping.get(seg, ()):
            source = index.get(candidate.lower())
            if source is not None and source not in mapping.values():
                mapping[seg] = source
                break
    wanted = convention.all_names
    present = sum(1 for n in wanted if n.lower() in index)
    used = set(mapping.values())
    unrecognised = tuple(n for n in names if n not in used)
    return SkeletonMatch(convention.name, convention.variant, mapping, present / len(wanted), unrecognised,
                         namespaced=convention.namespace is not None and bool(mapping))


def detect_convention(
    names: Sequence[str], path: str | Path | None = None, convention: str | None = None,
) -> SkeletonMatch:
    """Recognise the naming convention of a skeleton from its joint names.

    A variant is eligible only when it finds the trunk and all four limbs
    (:data:`DETECTION_REQUIRED`). Among eligible variants the one that finds the most canonical
    segments wins; ties go to a matched namespace (Mixamo), then to the higher score (the fraction
    of the variant's names, typical extra joints included, that the skeleton has).

    Args:
        names: the skeleton's joint names (End Sites excluded).
        path: the file, for error messages.
        convention: force this convention name (its best variant is used).

    Raises:
        InputError: no eligible convention (the message lists the names not recognised).
    """
    names = list(names)
    if convention is not None and convention not in CONVENTION_NAMES:
        raise InputError(path, None,
                         f"unknown convention {convention!r} (known: {', '.join(CONVENTION_NAMES)})")
    candidates = [c for c in CONVENTIONS if convention is None or c.name == convention]
    matches = [match_convention(names, c) for c in candidates]
    eligible = [m for m in matches if all(seg in m.mapping for seg in DETECTION_REQUIRED)]
    if eligible:
        return max(eligible, key=SkeletonMatch.rank)
    best = max(matches, key=lambda m: (sum(seg in m.mapping for seg in DETECTION_REQUIRED), m.score))
    missing = [seg for seg in DETECTION_REQUIRED if seg not in best.mapping]
    unknown = _abbreviate(best.unrecognised)
    what = f"convention {convention!r}" if convention else "unknown skeleton"
    raise InputError(
        path, None,
        f"{what}: joint names not recognised: {unknown}; closest convention {best.convention}/{best.variant} "
        f"lacks {', '.join(missing)}; give a mapping file {{canonical_segment: joint_name}}",
    )


def _abbreviate(names: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown or "(none)"


def load_mapping_file(path: str | Path) -> dict[str, str]:
    """Read a user mapping file: YAML or JSON ``{canonical_segment: source_joint_name}``.

    Raises:
        InputError: unreadable file, not a dictionary of strings, or unknown segment names.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read mapping file: {exc}") from None
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        line = getattr(exc, "lineno", None) if line is None else line + 1
        where = f"line {line}" if line else None
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(path, where, f"not valid YAML/JSON: {msg}") from None
    if not isinstance(data, dict) or not data:
        raise InputError(path, None,
                         "a mapping file must be a non-empty dictionary {canonical_segment: joint_name}")
    out: dict[str, str] = {}
    for key, value in data.items():
        if key not in CANONICAL_SEGMENTS:
            raise InputError(path, None,
                             f"unknown canonical segment {key!r} (known: {', '.join(CANONICAL_SEGMENTS)})")
        if not isinstance(value, str) or not value.strip():
            raise InputError(path, None, f"segment {key!r} must map to a joint name, got {value!r}")
        out[key] = value.strip()
    return out


def apply_mapping(
    names: Sequence[str], mapping: Mapping[str, str], path: str | Path | None = None,
    mapping_path: str | Path | None = None,
) -> SkeletonMatch:
    """Check a user mapping against a skeleton's joint names (exact names first, then ignoring case).

    Raises:
        InputError: a mapped joint does not exist, or a required segment is missing.
    """
    exact = set(names)
    folded = {n.lower(): n for n in names}
    resolved: dict[str, str] = {}
    for seg in CANONICAL_SEGMENTS:
        if seg not in mapping:
            continue
        source = mapping[seg]
        if source not in exact:
            source = folded.get(source.lower(), "")
        if not source:
            origin = f"mapping file {mapping_path}" if mapping_path else "the mapping"
            raise InputError(
                path, None,
                f"{origin} names joint {mapping[seg]!r} for {seg}, which the skeleton lacks "
                f"(joints: {_abbreviate(list(names))})",
            )
        resolved[seg] = source
    missing = [seg for seg in REQUIRED_SEGMENTS if seg not in resolved]
    if missing:
        raise InputError(path, None, f"mapping lacks the required segments {', '.join(missing)}")
    used = set(resolved.values())
    return SkeletonMatch("mapping", str(mapping_path or "<mapping>"), resolved, 1.0,
                         tuple(n for n in names if n not in used))


def resolve_skeleton(
    names: Sequence[str], path: str | Path | None = None, *,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
) -> SkeletonMatch:
    """Canonical mapping for a skeleton: a user mapping (file path or dict) if given, else detection."""
    if mapping is not None:
        if isinstance(mapping, Mapping):
            return apply_mapping(names, mapping, path)
        return apply_mapping(names, load_mapping_file(mapping), path, mapping_path=mapping)
    return detect_convention(names, path, convention)


def convention_mapping(name: str, variant: str | None = None) -> dict[str, str]:
    """The canonical -> joint name mapping of a convention (first candidate names; with the Mixamo
    namespace). Handy to rename a skeleton into another convention."""
    for conv in CONVENTIONS:
        if conv.name == name and (variant is None or conv.variant == variant):
            prefix = f"{conv.namespace}:" if conv.namespace else ""
            return {seg: prefix + cands[0] for seg, cands in conv.mapping.items()}
    raise KeyError(f"no convention {name!r}" + (f" variant {variant!r}" if variant else ""))
