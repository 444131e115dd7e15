"""Robot footsteps from the person's, and the sole paths between them.

Each stance phase of a human foot (:class:`retarget.contacts.ContactPhases`) becomes one robot
footstep: a flat sole placement on z = 0, (x, y) m and yaw rad in the robot's world. The step is
placed from the person's step relative to a reference footprint, the other foot's when it is on
the ground at touch-down (walking), else the same foot's previous one (hops), expressed in that
footprint's frame: forward and turning as the person, scaled by the robot/person leg-length ratio
s; sideways the robot's own stance width plus s times the person's deviation from their usual
walking width (:func:`_walking_width`). Then the
step is kept within the leg's reach (the largest distance between the two soles), at least a
minimum lateral separation from the other sole and clear of its rectangle (separating-axis test).
Timing is the person's.

Between lift-off and touch-down a sole rises by ``h * 64 tau^3 (1 - tau)^3`` (clearance h at
mid-swing; zero velocity and acceleration at both ends) and, once it is off the floor, moves
horizontally and turns by a quintic in time (:func:`swing_profile`); it is flat all the way and
lands flat, vertically and at rest.

The base reference follows the feet as the person's pelvis follows theirs: the pelvis offset from
the standing feet (their mean weighted by the smoothed stance, :func:`anchor_weights`), in their
heading frame, scaled by s and added to the robot's standing offset.

Frames: world z up; the person's points are the reader's world (normalised: z up, m), the robot's
the conversion's world (the standing soles at frame 0). Frame indices are the clip's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.contacts import ContactPhases
from retarget.gait_timing import TimingChange, TimingLimits, adapt_timing

__all__ = ["FOOTSTEP_COLUMNS", "FootstepPlan", "StepLimits", "plan_footsteps", "rectangles_overlap"]

#: Time over which a foot's stance is averaged into its share of the pelvis anchor, s.
ANCHOR_SMOOTHING_S = 0.3

#: Columns of :attr:`FootstepPlan.footsteps` (and of the trajectory file's ``footsteps``).
FOOTSTEP_COLUMNS = ("side", "x", "y", "yaw", "first_frame", "last_frame", "person_x", "person_y",
                    "person_yaw")


@dataclass(frozen=True)
class StepLimits:
    """What a robot footstep must respect.

    Attributes:
        reach: the largest horizontal distance between the two sole origins, m.
        separation: the smallest lateral distance of a sole origin from the other sole's, in that
            sole's frame, m (no crossing).
        clearance: the smallest swing height, m. sole: (x0, x1, y0, y1) the sole rectangle in its
            frame, m. gap: the smallest distance kept between the two rectangles, m.
        max_turn: the largest yaw between the two soles, rad.
    """

    reach: float
    separation: float
    clearance: float
    sole: tuple[float, float, float, float]
    gap: float = 0.01
    max_turn: float = np.radians(60.0)


@dataclass(frozen=True)
class FootstepPlan:
    """The robot's footsteps and, per clip frame, where its soles are.

    Attributes:
        footsteps: (K, 9) rows of :data:`FOOTSTEP_COLUMNS` (side 0 left, 1 right; frames inclusive;
            the person's footprint mapped into the robot's world and scaled, for comparison).
        positions: (N, 2, 3) sole origins (left, right), world, m. yaws: (N, 2) rad.
        contacts: (N, 2) bool, the sole is on its footstep (stance).
        base_xy: (N, 2) the base reference, world, m.
        fade: (N, 2) the share of the latest footstep in the sole's placement (1 in stance, from 1
            to 0 over a swing): a footstep shifted at touch-down carries its shift that much.
        adjusted: footsteps moved by the limits (reach, separation, overlap, turn).
        timing: the changes of the person's timing (:func:`retarget.gait_timing.adapt_timing`;
            empty when the plan keeps it).
    """

    footsteps: np.ndarray
    positions: np.ndarray
    yaws: np.ndarray
    contacts: np.ndarray
    base_xy: np.ndarray
    fade: np.ndarray
    adjusted: int = 0
    timing: tuple[TimingChange, ...] = ()


def _rot(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def rectangle_corners(xy: np.ndarray, yaw: float, sole: tuple[float, float, float, float],
                      grow: float = 0.0) -> np.ndarray:
    """(4, 2) corners of a sole rectangle (x0, x1, y0, y1 in its frame, grown by ``grow`` m) placed at
    ``xy`` (2,) with heading ``yaw``."""
    x0, x1, y0, y1 = sole
    x0, x1, y0, y1 = x0 - grow, x1 + grow, y0 - grow, y1 + grow
    local = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return local @ _rot(yaw).T + xy


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex quadrilaterals (4, 2) overlap (separating-axis test)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for nx, ny in np.stack([edges[:, 1], -edges[:, 0]], axis=1):
            axis = np.array([nx, ny])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def footprints(phases: ContactPhases, heel: np.ndarray, toe: np.ndarray, valid: np.ndarray) -> list[tuple]:
    """The person's footprints: per stance phase (side, first, last, xy (2,), yaw), in time order.

    The point of a foot is the midpoint of heel and toe (the heel without toes), its heading the
    heel-to-toe direction (the previous heading without toes); both the median over the stance.
    """
    out = []
    for side in (0, 1):
        yaw_prev = 0.0
        for first, last in phases.intervals(side):
            sl = slice(first, last + 1)
            ok_h, ok_t = valid[sl, side, 0], valid[sl, side, 1]
            h, t = heel[sl, side, :2], toe[sl, side, :2]
            both = ok_h & ok_t
            if both.any():
                mid = 0.5 * (h[both] + t[both])
                d = t[both] - h[both]
                yaw = float(np.arctan2(np.median(d[:, 1]), np.median(d[:, 0])))
            else:
                pts = h[ok_h] if ok_h.any() else t[ok_t] if ok_t.any() else heel[first:first + 1, side, :2]
                mid, yaw = pts, yaw_prev
            yaw_prev = yaw
            out.append((side, first, last, np.median(mid, axis=0), yaw))
    out.sort(key=lambda r: (r[1], r[0]))
    return out


def plan_footsteps(phases: ContactPhases, heel: np.ndarray, toe: np.ndarray, valid: np.ndarray,
                   pelvis: np.ndarray, scale: float, standing_soles: np.ndarray, standing_yaws: np.ndarray,
                   standing_base: np.ndarray, limits: StepLimits,
                   captured: tuple[int, int] | None = None,
                   timing: TimingLimits | None = None) -> FootstepPlan:
    """Plan the robot's footsteps and sole paths for a clip.

    Args:
        phases: the person's contact phases (N frames). heel, toe: (N, 2, 3) foot points (left,
            right), world, m. valid: (N, 2, 2) bool [frame, side, heel/toe]. pelvis: (N, 3) m.
        scale: robot/person leg-length ratio. standing_soles: (2, 3) the robot's soles at frame 0,
            standing_yaws: (2,) rad; standing_base: (3,) its base, m (world).
        limits: the robot's :class:`StepLimits`.
        captured: the frames [a, b) that hold the person's motion (default all; see :func:`sole_paths`).
        timing: when given, the schedule is adapted to it (:func:`retarget.gait_timing.adapt_timing`:
            double supports lengthened, hops on one foot joined); None keeps the person's timing.
    """
    n = len(phases.stance)
    captured = (0, n) if captured is None else captured
    prints = footprints(phases, heel, toe, valid)
    person0 = _person_start(prints, heel, toe, valid, captured[0])
    # each foot's turn-out at the start (its heading minus the feet's mean heading) is the person's,
    # not a step: headings are taken relative to it
    mean0 = float(np.arctan2(np.sin(person0[0][1]) + np.sin(person0[1][1]),
                             np.cos(person0[0][1]) + np.cos(person0[1][1])))
    turn_out = {side: float(_wrap(person0[side][1] - mean0)) for side in (0, 1)}
    person0 = {side: (person0[side][0], mean0) for side in (0, 1)}
    # a stance wholly before the capture (a foot the person has in the air at the start stands in
    # the lead-in) or after it (one still in the air at the end lands in the held end) has no heading
    # of its own: the feet's first one, the foot's previous one
    headed, previous = [], {0: mean0, 1: mean0}
    for side, first, last, xy, yaw in prints:
        if captured[0] <= last and first < captured[1]:
            previous[side] = float(_wrap(yaw - turn_out[side]))
        headed.append((side, first, last, xy, previous[side]))
    prints = headed
    robot_prints: dict[int, tuple[np.ndarray, float]] = {0: (standing_soles[0, :2], float(standing_yaws[0])),
                                                        1: (standing_soles[1, :2], float(standing_yaws[1]))}
    person_prints = dict(person0)
    width_p = _walking_width(prints, phases, _lateral(person0[0], person0[1]))
    width_r = _lateral(robot_prints[0], robot_prints[1])
    align = _alignment(person0, robot_prints, scale)
    rows, local, adjusted, started = [], [], 0, set()
    settle = int(round(0.15 * phases.fps))
    for side, first, last, xy, yaw in prints:
        other = 1 - side
        grounded_other = _stance_at(phases, other, first)
        ref_side = other if grounded_other else side
        p_ref, r_ref = person_prints[ref_side], robot_prints[ref_side]
        d = _rot(-p_ref[1]) @ (xy - p_ref[0])
        if ref_side != side:
            sigma = 1.0 if side == 0 else -1.0
            d_r = np.array([scale * d[0], sigma * width_r + scale * (d[1] - sigma * width_p)])
        else:
            d_r = scale * d
        yaw_r = r_ref[1] + float(_wrap(yaw - p_ref[1]))
        xy_r = r_ref[0] + _rot(r_ref[1]) @ d_r
        if side not in started and first <= settle:
            xy_r, yaw_r = robot_prints[side]             # standing on it from the start
            first = 0
        else:
            xy_r, yaw_r, moved = _within_limits(xy_r, yaw_r, side, robot_prints[other], limits)
            adjusted += moved
        started.add(side)
        robot_prints[side] = (xy_r, yaw_r)
        person_prints[side] = (xy, yaw)
        hx, hy, hyaw = align(xy, yaw)
        rows.append([side, xy_r[0], xy_r[1], yaw_r, first, last, hx, hy, hyaw])
        local.append([xy[0], xy[1], yaw])
    footsteps = np.array(rows, dtype=float).reshape(-1, len(FOOTSTEP_COLUMNS))
    start = np.array([[*person0[side][0], person0[side][1]] for side in (0, 1)])
    local = np.array(local).reshape(-1, 3)
    changes: tuple[TimingChange, ...] = ()
    if timing is not None:
        adapted = adapt_timing(footsteps, n, phases.fps, timing)
        footsteps, local, changes = adapted.footsteps, local[adapted.rows], tuple(adapted.changes)
    positions, yaws, contacts, fade = sole_paths(
        footsteps, n, standing_soles, standing_yaws, phases, heel, toe, scale, limits.clearance,
        local, start, captured)
    base_xy = _base_reference(positions, yaws, heel, toe, valid, pelvis, scale, standing_base,
                              anchor_weights(phases.stance, phases.fps))
    return FootstepPlan(footsteps, positions, yaws, contacts, base_xy, fade, adjusted, changes)


def _person_start(prints, heel, toe, valid, captured_from: int = 0) -> dict[int, tuple[np.ndarray, float]]:
    """Each foot's first footprint (xy, yaw): its first stance's that reaches the captured frames
    (from ``captured_from`` on), else where it is at frame 0."""
    start = {}
    for side in (0, 1):
        first = next((p for p in prints if p[0] == side and p[2] >= captured_from), None)
        if first is not None:
            start[side] = (first[3], first[4])
        else:
            start[side] = (0.5 * (heel[0, side, :2] + toe[0, side, :2]) if valid[0, side].all()
                           else heel[0, side, :2], 0.0)
    return start


def _walking_width(prints: list[tuple], phases: ContactPhases, standing: float) -> float:
    """The person's usual lateral distance between the feet at touch-down (m): the median, over the
    footprints placed while the other foot stands, of the distance from the other foot's latest
    footprint in its frame (left of the right foot positive); ``standing`` without such steps. People
    walk narrower than they stand: the robot walks at its own standing width when the person walks at
    this one."""
    latest: dict[int, tuple[np.ndarray, float]] = {}
    widths = []
    for side, first, _, xy, yaw in prints:
        other = 1 - side
        if other in latest and _stance_at(phases, other, first):
            lateral = _lateral((xy, yaw), latest[other])
            widths.append(lateral if side == 0 else -lateral)
        latest[side] = (xy, yaw)
    return float(np.median(widths)) if widths else standing


def _lateral(a: tuple[np.ndarray, float], b: tuple[np.ndarray, float]) -> float:
    """How far footprint ``a`` lies to the left of footprint ``b``, in b's frame (m)."""
    return float((_rot(-b[1]) @ (a[0] - b[0]))[1])


def _stance_at(phases: ContactPhases, side: int, frame: int) -> bool:
    return bool(phases.stance[frame, side])


def _alignment(person0, robot0, scale: float):
    """The map person world -> robot world that takes the person's first footprints' midpoint and
    mean heading onto the robot's standing soles', scaling by ``scale``: (xy, yaw) -> (x, y, yaw)."""
    pm = 0.5 * (person0[0][0] + person0[1][0])
    rm = 0.5 * (robot0[0][0] + robot0[1][0])
    turn = float(_wrap(0.5 * (robot0[0][1] + robot0[1][1]) - 0.5 * (person0[0][1] + person0[1][1])))

    def align(xy: np.ndarray, yaw: float) -> tuple[float, float, float]:
        x, y = rm + scale * (_rot(turn) @ (xy - pm))
        return float(x), float(y), float(_wrap(yaw + turn))
    return align


def _within_limits(xy: np.ndarray, yaw: float, side: int, other: tuple[np.ndarray, float],
                   limits: StepLimits) -> tuple[np.ndarray, float, int]:
    """The footstep moved to respect the limits relative to the other sole: turn, reach, lateral
    separation, no overlap. Returns (xy, yaw, 1 if moved else 0)."""
    o_xy, o_yaw = other
    moved = 0
    turn = float(_wrap(yaw - o_yaw))
    if abs(turn) > limits.max_turn:
        yaw, moved = o_yaw + np.sign(turn) * limits.max_turn, 1
    sigma = 1.0 if side == 0 else -1.0
    d = _rot(-o_yaw) @ (xy - o_xy)
    if sigma * d[1] < limits.separation:
        d[1], moved = sigma * limits.separation, 1
    dist = float(np.linalg.norm(d))
    if dist > limits.reach:
        # shorten forward first, keeping the lateral separation
        lat = sigma * max(sigma * d[1], limits.separation)
        fwd = np.sign(d[0]) * np.sqrt(max(limits.reach**2 - lat**2, 0.0))
        d, moved = np.array([fwd if abs(fwd) < abs(d[0]) else d[0], lat]), 1
    for _ in range(60):
        a = rectangle_corners(o_xy + _rot(o_yaw) @ d, yaw, limits.sole, limits.gap / 2)
        b = rectangle_corners(o_xy, o_yaw, limits.sole, limits.gap / 2)
        if not rectangles_overlap(a, b):
            break
        d, moved = d + np.array([0.0, sigma * 0.005]), 1
    return o_xy + _rot(o_yaw) @ d, float(yaw), moved


#: Share of a swing at each end in which the sole only rises (lift-off) or only descends (touch-down).
VERTICAL_SHARE = 0.15


def swing_profile(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal blend and height shape at tau in [0, 1] (the swing's share of time).

    The height shape is ``64 t^3 (1 - t)^3`` (1 at mid-swing); the horizontal blend is the quintic
    ``10 s^3 - 15 s^4 + 6 s^5`` of ``s = (t - d) / (1 - 2 d)`` clipped to [0, 1], d =
    :data:`VERTICAL_SHARE`: the sole lifts before it moves and lands vertically. Both have zero
    velocity and acceleration at the ends."""
    tau = np.clip(tau, 0.0, 1.0)
    s = np.clip((tau - VERTICAL_SHARE) / (1.0 - 2.0 * VERTICAL_SHARE), 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2), 64.0 * tau**3 * (1 - tau) ** 3


#: Share of a swing at each end over which the person's own swing shape fades in and out.
SHAPE_RAMP = 0.3


def shape_window(tau: np.ndarray) -> np.ndarray:
    """The weight (0 at the ends, 1 in the middle) of the person's swing shape at tau in [0, 1]: the
    quintic ramp over :data:`SHAPE_RAMP` of the swing at each end (zero velocity and acceleration
    where it starts)."""
    r = np.clip(np.minimum(tau, 1.0 - tau) / SHAPE_RAMP, 0.0, 1.0)
    return r**3 * (10 - 15 * r + 6 * r**2)


def sole_paths(footsteps: np.ndarray, n: int, standing_soles: np.ndarray, standing_yaws: np.ndarray,
               phases: ContactPhases, heel: np.ndarray, toe: np.ndarray, scale: float, clearance: float,
               person_prints: np.ndarray, person_start: np.ndarray,
               captured: tuple[int, int] | None = None) -> tuple[np.ndarray, ...]:
    """Per frame the sole origins (N, 2, 3), yaws (N, 2), stance flags (N, 2) and the share (N, 2)
    of the latest footstep in the sole's placement (1 in stance, falling to 0 over a swing: how much
    of a shift of that footstep the path carries) of a footstep list.

    A foot rests on its latest footstep (the standing sole before its first) and swings towards its
    next one from the previous stance's last frame to the next one's first: the straight swing of
    :func:`swing_profile` (clearance ``clearance`` at mid-swing) plus the person's own swing shape,
    scaled, weighted by :func:`shape_window`: horizontally their foot's departure from their own
    straight line between the two footprints, turned into the robot's footprints' frame; vertically
    their foot's rise (its lower point, heel or toes, above its median height in stance). A foot whose
    last stance ends before the clip does stays down (the robot ends standing).

    Args:
        person_prints: (K, 3) per footstep row the person's footprint it comes from (x, y, yaw in
            the person's world, headings relative to each foot's turn-out). person_start: (2, 3)
            each foot's first footprint, the same way.
        captured: the frames [a, b) that hold the person's motion (default all); outside them (a
            lead-in or held end) the person's swing shape is zero.
    """
    captured = (0, n) if captured is None else captured
    positions = np.zeros((n, 2, 3))
    yaws = np.zeros((n, 2))
    contacts = np.ones((n, 2), dtype=bool)
    fade = np.ones((n, 2))
    low = np.minimum(heel[..., 2], toe[..., 2])           # (N, 2) the foot's lower point, m
    rest = [float(np.median(low[phases.stance[:, s], s])) if phases.stance[:, s].any() else phases.ground
            for s in (0, 1)]
    foot = 0.5 * (heel[..., :2] + toe[..., :2])           # (N, 2, 2) the person's foot point
    for side in (0, 1):
        xy, yaw, lift = standing_soles[side, :2], float(standing_yaws[side]), 0
        p_yaw = float(person_start[side, 2])
        positions[:, side, :2], yaws[:, side] = xy, yaw
        rows = np.flatnonzero(footsteps[:, 0] == side)
        for i in rows:
            first, last = int(footsteps[i, 4]), int(footsteps[i, 5])
            new_xy, new_yaw = footsteps[i, 1:3], float(footsteps[i, 3])
            q_yaw = float(person_prints[i, 2])
            if first > lift:
                k = np.arange(lift, first + 1)
                tau = (k - lift) / (first - lift)
                blend, bump = swing_profile(tau)
                w = shape_window(tau)
                departure, rise = _swing_shape(foot[k, side], low[k, side] - rest[side], blend,
                                               (k >= captured[0]) & (k < captured[1]))
                turn = (1 - blend) * float(_wrap(yaw - p_yaw)) + blend * float(_wrap(new_yaw - q_yaw))
                departure = scale * np.einsum("nij,nj->ni", _rots(turn), departure)
                positions[k, side, :2] = xy + blend[:, None] * (new_xy - xy) + w[:, None] * departure
                positions[k, side, 2] = clearance * bump + w * scale * np.maximum(rise, 0.0)
                yaws[k, side] = yaw + blend * float(_wrap(new_yaw - yaw))
                contacts[lift + 1:first, side] = False
                fade[k[:-1], side] = 1.0 - blend[:-1]           # the landing frame is the new stance's
            positions[first:, side, :2], positions[first:, side, 2] = new_xy, 0.0
            yaws[first:, side] = new_yaw
            xy, yaw, lift, p_yaw = new_xy, new_yaw, last, q_yaw
    return positions, yaws, contacts, fade


def anchor_weights(stance: np.ndarray, fps: float) -> np.ndarray:
    """(N, 2) how much each foot anchors the pelvis: its stance smoothed over :data:`ANCHOR_SMOOTHING_S`
    (a moving average), normalised to sum 1 (equal shares where neither foot stands)."""
    width = max(1, int(round(ANCHOR_SMOOTHING_S * fps)))
    kernel = np.ones(width) / width
    pad = (width // 2, width - 1 - width // 2)
    w = np.stack([np.convolve(np.pad(stance[:, s].astype(float), pad, mode="edge"), kernel, mode="valid")
                  for s in (0, 1)], axis=1)
    total = w.sum(axis=1, keepdims=True)
    return np.where(total > 1e-9, w / np.maximum(total, 1e-9), 0.5)


def _swing_shape(foot: np.ndarray, rise: np.ndarray, blend: np.ndarray,
                 captured: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The person's swing shape over one swing: their foot's departure (M, 2) from the straight
    (blended) line between where it is at the first and last captured frames of the swing, and its
    rise (M,) minus the line between those two rises; zero on frames not captured (so the shape is
    continuous where a swing runs into a lead-in or held end)."""
    departure, extra = np.zeros((len(blend), 2)), np.zeros(len(blend))
    idx = np.flatnonzero(captured)
    if len(idx) < 2:
        return departure, extra
    a, b = idx[0], idx[-1]
    span = blend[b] - blend[a]
    u = np.clip((blend - blend[a]) / span, 0.0, 1.0) if span > 1e-12 else np.linspace(0, 1, len(blend))
    sl = slice(a, b + 1)
    departure[sl] = foot[sl] - (foot[a] + u[sl, None] * (foot[b] - foot[a]))
    extra[sl] = rise[sl] - (rise[a] + u[sl] * (rise[b] - rise[a]))
    return departure, extra


def _base_reference(positions: np.ndarray, yaws: np.ndarray, heel: np.ndarray, toe: np.ndarray,
                    valid: np.ndarray, pelvis: np.ndarray, scale: float, standing_base: np.ndarray,
                    weights: np.ndarray) -> np.ndarray:
    """(N, 2) base xy: the robot's anchor plus the person's pelvis offset from their anchor (in the
    anchor's heading frame, scaled), relative to the offsets of frame 0. The anchor of the feet is
    their weighted mean (``weights`` (N, 2), :func:`anchor_weights`: the standing feet)."""
    n = len(positions)
    both = valid.all(axis=2)
    feet = np.where(both[..., None], 0.5 * (heel[..., :2] + toe[..., :2]), heel[..., :2])
    d = toe[..., :2] - heel[..., :2]
    p_yaw = np.where(both, np.arctan2(d[..., 1], d[..., 0]), 0.0)
    p_head = np.arctan2((weights * np.sin(p_yaw)).sum(axis=1), (weights * np.cos(p_yaw)).sum(axis=1))
    p_mid = np.einsum("ns,nsi->ni", weights, feet)
    r_mid = np.einsum("ns,nsi->ni", weights, positions[:, :, :2])
    r_head = np.arctan2((weights * np.sin(yaws)).sum(axis=1), (weights * np.cos(yaws)).sum(axis=1))
    offset_p = np.einsum("nji,nj->ni", _rots(p_head), pelvis[:, :2] - p_mid)      # R^T (pelvis - mid)
    offset_r0 = _rot(-r_head[0]) @ (standing_base[:2] - r_mid[0])
    local = offset_r0 + scale * (offset_p - offset_p[0])
    return r_mid + np.einsum("nij,nj->ni", _rots(r_head), local)[:n]


def _rots(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
