"""Reading the traces robots write (ANIMOTION_SHOW_TRACE) and measuring the skew
between robots: how far apart in real time they sent the same show frame. Used
by the tests and benchmarks/show.py; needs no DDS.

A robot `<robot>` writes three files: `<robot>.csv` (each frame handed to its
motor process: frame, show time, monotonic time, lateness, following, values),
`<robot>.sent.csv` (its motor loop: show frame, monotonic time it went to the
driver — the wire) and `<robot>.commands.csv` (each log entry taken while
following: seq, show time, margin = show time minus the robot's time then;
negative: it came late); `<robot>.join.csv` (the monotonic time of each step of
its start, up to its first show frame handed over: where a rejoin's time goes)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animotion.runtime.motor import clock


@dataclass
class Trace:
    frame: np.ndarray  # [N] frame index (show frame while following)
    show_time: np.ndarray  # [N]
    sent: np.ndarray  # [N] time.monotonic() when handed to the motor process
    late: np.ndarray  # [N] seconds after its deadline (the robot's own scheduling)
    following: np.ndarray  # [N] bool
    values: np.ndarray  # [N, D]
    dof_names: list[str]


def read_trace(path: str | Path) -> Trace:
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Trace(a[:, 0].astype(int), a[:, 1], a[:, 2], a[:, 3], a[:, 4] > 0, a[:, 5:], header[5:])


def followed(t: Trace, after: float = -np.inf, before: float = np.inf) -> dict[int, int]:
    """Show frame -> row, for the frames sent while following (the last stretch
    wins: a rejoin restarts the show frames' rows). Only rows sent in monotonic
    time [after, before) count."""
    rows = np.flatnonzero(t.following & (t.sent >= after) & (t.sent < before))
    return {int(t.frame[r]): int(r) for r in rows}


def skew(traces: list[Trace], *, deadlines: bool = False, before: float = np.inf) -> np.ndarray:
    """For each show frame every trace followed: max - min of the send times (seconds).
    With `deadlines`, of the times each robot meant to send it (sent - late): how well
    the robots' clock estimates agree, without their scheduling. Only frames sent
    before monotonic time `before` count (one show, when a conductor came back)."""
    maps = [followed(t, before=before) for t in traces]
    common = sorted(set.intersection(*(set(m) for m in maps))) if maps else []
    if not common:
        return np.zeros(0)
    rows = [[m[k] for k in common] for m in maps]
    sent = np.array([t.sent[r] - (t.late[r] if deadlines else 0.0) for t, r in zip(traces, rows)])
    return sent.max(axis=0) - sent.min(axis=0)


def sent_path(trace: str | Path) -> str:
    """The motor loop's send log beside a frame trace `<robot>.csv`: `<robot>.sent.csv`."""
    return _beside(trace, ".sent.csv")


def commands_path(trace: str | Path) -> str:
    """The commands trace beside a frame trace `<robot>.csv`: `<robot>.commands.csv`."""
    return _beside(trace, ".commands.csv")


def join_path(trace: str | Path) -> str:
    """The start-up milestones beside a frame trace `<robot>.csv`: `<robot>.join.csv`."""
    return _beside(trace, ".join.csv")


def read_join(path: str | Path) -> dict[str, float]:
    """Milestone -> monotonic time (`ShowRobot.mark`), in the order they came."""
    with open(path, encoding="utf-8") as f:
        rows = [ln.strip().split(",") for ln in f.readlines()[1:] if ln.strip()]
    return {name: float(t) for name, t in rows}


def _beside(trace: str | Path, suffix: str) -> str:
    t = str(trace)
    return (t[:-4] if t.endswith(".csv") else t) + suffix


def read_sent(path: str | Path, after: float = -np.inf, before: float = np.inf) -> dict[int, float]:
    """Show frame -> monotonic time its motor loop first sent it (within [after, before))."""
    a = np.loadtxt(path, delimiter=",", ndmin=2)
    out: dict[int, float] = {}
    for tag, t in a if a.size else []:
        if after <= t < before:
            out.setdefault(int(tag), float(t))
    return out


def wire_skew(sent: list[dict[int, float]]) -> np.ndarray:
    """For each show frame every robot's motor loop sent: max - min of the send times
    (seconds). On one machine every process reads the same monotonic clock."""
    common = sorted(set.intersection(*(set(m) for m in sent))) if sent else []
    if not common:
        return np.zeros(0)
    t = np.array([[m[k] for k in common] for m in sent])
    return t.max(axis=0) - t.min(axis=0)


def read_commands(path: str | Path) -> np.ndarray:
    """[N, 3]: seq, show time, margin (seconds; negative: after frames at its time were computed)."""
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def percentiles(x: np.ndarray) -> tuple[float, float, float]:
    """(p50, p99, max), or NaNs for no data (the motor loop's own percentiles: numpy's values)."""
    if len(x) == 0:
        return (float("nan"),) * 3
    p50, p99 = clock.percentiles(np.asarray(x, dtype=np.float64), (50, 99))
    return p50, p99, float(np.max(x))
