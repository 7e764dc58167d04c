"""What a program offers, by name: the one list `animotion list` prints and
usage errors quote. Works on a loaded Plan, so a `.plan` needs no compiler."""
from __future__ import annotations

# (heading, Plan attribute) in the order a user meets them
TABLES = (("DOFs", "dof_names"), ("actions", "action_names"), ("behaviours", "behaviour_names"),
          ("scenes", "scene_names"), ("inputs", "input_names"), ("filters", "filter_names"))


def names(plan, attr: str) -> list[str]:
    return list(getattr(plan, attr))


def choices(plan) -> str:
    """`behaviours: A, B; scenes: demo` (what --behaviour and --scene accept)."""
    b = ", ".join(names(plan, "behaviour_names")) or "(none)"
    s = ", ".join(names(plan, "scene_names")) or "(none)"
    return f"behaviours: {b}; scenes: {s}"


def describe(plan) -> list[str]:
    """Lines for `animotion list`: the robot, then each table with its names."""
    import numpy as np

    lines = [f"robot {plan.robot or '(unnamed)'}"]
    for heading, attr in TABLES:
        items = names(plan, attr)
        if attr == "dof_names":
            rel = np.asarray(plan.dof_kind) == 1
            items = [f"{n} (relative)" if r else n for n, r in zip(items, rel)]
        if attr == "input_names":  # `gaze.x~0.4s` is a delayed copy the compiler adds, not an input to set
            items = [n for n in items if "~" not in n]
        if attr == "behaviour_names" and plan.idle_behaviour >= 0:
            items[plan.idle_behaviour] += " (idle)"
        lines.append(f"{heading} ({len(items)}): {', '.join(items) if items else '-'}")
    return lines
