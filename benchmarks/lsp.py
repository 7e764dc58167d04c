"""The language server's re-check latency: what a keystroke costs before the squiggles update.

    python benchmarks/lsp.py [--quick]

For the pet library, the compile benchmark's generated program cut to 500 actions
(the issue's target: a re-check within 150 ms) and the full 1000-action program,
it times one re-check after a one-character edit inside one action, with the
server's statement cache warm (as while typing), and the first check of the file
(as on opening it). Baseline, measured in the same run: the same re-check
without the cache (what `animotion lint` does every time). Medians of several runs.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compile as compile_bench  # noqa: E402 — the compile benchmark's program generator
from compile import generate  # noqa: E402

TARGET_500 = 0.150  # seconds


def programs() -> list[tuple[str, str, str]]:
    from animotion.library import path_of

    pet = Path(path_of("pet.act"))
    full = generate()
    compile_bench.N_ACTIONS, compile_bench.N_BEHAVIOURS = 500, 50  # the same generator, half the size
    cut = generate()
    return [("pet library", str(pet), pet.read_text(encoding="utf-8")),
            ("500 actions", "<bench500>", cut),
            ("1000 actions", "<bench1000>", full)]


def edit(text: str, k: int) -> str:
    """One more blank inside one action's first tuple, a different count each run (as typing)."""
    i = text.index("(", text.index("action ", len(text) // 2))
    return text[: i + 1] + " " * (k + 1) + text[i + 1 :]


def timed(fn) -> tuple[float, float]:
    """(wall, CPU) seconds: on a shared machine the CPU time is what the check itself costs."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> int:
    from animotion.dsl import grammar
    from animotion.dsl.parser import StatementCache
    from animotion.lsp.analysis import analyse

    quick = "--quick" in sys.argv[1:]
    runs = 3 if quick else 7
    grammar()  # built once per process, as in the server
    print("re-check latency after a one-character edit (median of %d; wall clock, and CPU time in brackets:" % runs)
    print("on a loaded machine the wall clock includes waiting for a core)")
    print(f"{'program':<14} {'first check':>12} {'re-check':>18} {'no cache':>18} {'speed-up':>9}")
    cpu_500 = wall_500 = None
    for label, path, text in programs():
        cache = StatementCache()
        first, _ = timed(lambda: analyse(text, path, cache))
        warm, cold = [], []
        for k in range(runs):
            changed = edit(text, k)
            warm.append(timed(lambda: analyse(changed, path, cache)))
            cold.append(timed(lambda: analyse(changed, path)))
        (w, wc), (c, cc) = (tuple(statistics.median(x) for x in zip(*m)) for m in (warm, cold))
        print(f"{label:<14} {first * 1e3:>9.0f} ms {w * 1e3:>7.0f} ms ({wc * 1e3:>4.0f} cpu) {c * 1e3:>7.0f} ms ({cc * 1e3:>4.0f} cpu) {c / w:>8.1f}x")
        if label == "500 actions":
            wall_500, cpu_500 = w, wc
    verdict = "meets" if cpu_500 <= TARGET_500 else "misses"
    print(f"500 actions: re-check {wall_500 * 1e3:.0f} ms wall, {cpu_500 * 1e3:.0f} ms CPU: {verdict} the {TARGET_500 * 1e3:.0f} ms target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
