"""The bout script: a seeded sequence of range work, exchanges and clinches, and each boxer's actions in it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.synth.repertoire import COMBOS, DEFENCES, PUNCHES, Action

RANGE_DISTANCE_M = 1.30
EXCHANGE_DISTANCE_M = 1.05
CLINCH_DISTANCE_M = 0.42
PUNCH_SLOT_S = 0.30 + 0.05  # longest onset -> peak, plus the hold
GAP_S = 0.06


@dataclass(frozen=True)
class Segment:
    """A stretch of the bout: ``kind`` 'range', 'exchange' or 'clinch'; ``attacker`` leads an exchange."""

    kind: str
    start_s: float
    end_s: float
    attacker: int = 0


@dataclass(frozen=True)
class Script:
    segments: tuple[Segment, ...]
    actions: tuple[Action, ...]


def punch_slot(kind: str) -> float:
    spec = PUNCHES[kind]
    return PUNCH_SLOT_S + spec.retract_s


def _plan_punch(rng: np.random.Generator, person: int, kind: str, start: float) -> Action:
    spec = PUNCHES[kind]
    time_to_peak = rng.uniform(0.22, 0.27)
    speed = rng.uniform(*spec.peak_speed_mps)
    peak = start + time_to_peak
    return Action(person, kind, start, peak, peak + spec.hold_s + spec.retract_s, 1.0, speed)


def _plan_defence(rng: np.random.Generator, person: int, kind: str, around_s: float) -> Action:
    duration = DEFENCES[kind][0]
    start = around_s - 0.45 * duration
    return Action(person, kind, start, start + 0.5 * duration, start + duration, float(rng.choice([-1.0, 1.0])))


def _segments(rng: np.random.Generator, seconds: float, n_boxers: int) -> list[Segment]:
    segs: list[Segment] = []
    t = 0.0
    first = min(seconds, rng.uniform(0.6, 1.4))
    segs.append(Segment("range", t, first))
    t = first
    while t < seconds - 1e-6:
        roll = rng.uniform()
        remaining = seconds - t
        recent_clinch = any(s.kind == "clinch" for s in segs[-2:])
        if n_boxers == 2 and roll < 0.15 and remaining >= 3.5 and t > 2.0 and not recent_clinch:
            length = rng.uniform(2.6, 3.4)
            segs.append(Segment("clinch", t, t + length))
        elif roll < 0.65 and remaining >= 1.6:
            length = rng.uniform(1.6, 2.6)
            segs.append(Segment("exchange", t, min(seconds, t + length), int(rng.integers(0, n_boxers))))
        else:
            length = rng.uniform(1.0, 2.2)
            segs.append(Segment("range", t, min(seconds, t + length)))
        t = segs[-1].end_s
    return segs


def _defend(rng: np.random.Generator, defender: int, punch: Action, actions: list[Action], busy: list[float]) -> None:
    roll = rng.uniform()
    if roll < 0.25:
        return
    kind = "block" if roll < 0.5 else ("slip" if roll < 0.8 else "roll")
    if PUNCHES[punch.kind].target == "body":
        kind = "block"
    action = _plan_defence(rng, defender, kind, punch.peak_s - 0.05)
    if action.start_s >= busy[defender] and action.start_s > 0.0:
        actions.append(action)
        busy[defender] = action.end_s + GAP_S


def write_script(rng: np.random.Generator, seconds: float, n_boxers: int) -> Script:
    """Segments covering [0, seconds] and the non-overlapping actions of each boxer inside them."""
    segs = _segments(rng, seconds, n_boxers)
    actions: list[Action] = []
    busy = [0.3] * n_boxers  # each boxer's next free time
    for seg in segs:
        if seg.kind == "clinch":
            for p in range(n_boxers):
                actions.append(Action(p, "clinch", seg.start_s, seg.start_s + 0.6, seg.end_s))
                busy[p] = seg.end_s + GAP_S
            continue
        if seg.kind == "exchange":
            attacker = seg.attacker
            t = max(seg.start_s + 0.35, busy[attacker])
            combo = COMBOS[int(rng.integers(len(COMBOS)))]
            for kind in combo:
                if t + punch_slot(kind) > seg.end_s:
                    break
                punch = _plan_punch(rng, attacker, kind, t)
                actions.append(punch)
                t = punch.end_s + GAP_S * rng.uniform(0.3, 1.5)
                if n_boxers == 2:
                    _defend(rng, 1 - attacker, punch, actions, busy)
            busy[attacker] = t
            continue
        # range: occasional jabs from either boxer
        t = seg.start_s + rng.uniform(0.2, 0.6)
        while t < seg.end_s:
            person = int(rng.integers(0, n_boxers))
            if t >= busy[person] and t + punch_slot("jab") < seg.end_s and rng.uniform() < 0.55:
                punch = _plan_punch(rng, person, "jab", t)
                actions.append(punch)
                busy[person] = punch.end_s + GAP_S
                if n_boxers == 2:
                    _defend(rng, 1 - person, punch, actions, busy)
            t += rng.uniform(0.4, 0.9)
    actions.sort(key=lambda a: (a.start_s, a.person))
    return Script(tuple(segs), tuple(actions))


def pair_distance(t_s: np.ndarray, segments: tuple[Segment, ...], clinch_m: float = CLINCH_DISTANCE_M
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(T,) s -> desired distance between the boxers' stance centres (T,) m, and the clinch flag (T,) bool.

    ``clinch_m`` is the stance-centre distance of a clinch: the motion widens it for a pair of deep chests. It
    changes the distance only inside the clinch segments (their ramps lie inside them).
    """
    d = np.full(t_s.shape, RANGE_DISTANCE_M)
    clinch = np.zeros(t_s.shape, dtype=bool)
    for seg in segments:
        if seg.kind == "range":
            continue
        target = EXCHANGE_DISTANCE_M if seg.kind == "exchange" else clinch_m
        ramp = 0.35 if seg.kind == "exchange" else 0.55
        rise = np.clip((t_s - seg.start_s) / ramp, 0, 1)
        fall = np.clip((seg.end_s - t_s) / ramp, 0, 1)
        w = np.minimum(rise, fall)
        w = w * w * (3 - 2 * w)
        d = np.minimum(d, RANGE_DISTANCE_M + w * (target - RANGE_DISTANCE_M))
        if seg.kind == "clinch":
            clinch |= (t_s >= seg.start_s) & (t_s <= seg.end_s)
    return d, clinch


def circling_rate(rng: np.random.Generator, t_s: np.ndarray, segments: tuple[Segment, ...]) -> np.ndarray:
    """(T,) rad/s: the pair circles during range work, barely during exchanges and clinches."""
    rate = np.zeros(t_s.shape)
    for seg in segments:
        inside = (t_s >= seg.start_s) & (t_s < seg.end_s)
        if seg.kind == "range":
            rate[inside] = rng.choice([-0.6, -0.35, 0.0, 0.35, 0.6])
        elif seg.kind == "exchange":
            rate[inside] = rng.uniform(-0.1, 0.1)
    kernel = np.hanning(max(3, int(0.4 * len(t_s) / max(t_s[-1], 1e-6))))
    kernel /= kernel.sum()
    return np.convolve(np.pad(rate, len(kernel), mode="edge"), kernel, mode="same")[len(kernel):-len(kernel)]
