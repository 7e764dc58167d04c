"""The show's pure parts (no DDS needed): the command log's JSON, a scene as
timed commands, command_at, the clock estimator and the skew measurement."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from animotion.compiler import build
from animotion.diagnostics import CommandError
from animotion.preview.server import parse_command
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime
from animotion.show import log
from animotion.show.clocksync import ClockSync
from animotion.show.trace import Trace, followed, percentiles, skew


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


def test_json_round_trips_through_the_preview_parser(pet):
    cmds = [C.Select("HAPPY", 0.5), C.Release("HAPPY"), C.SetInput("gaze.x", 0.25), C.Look(0.2, 0.7),
            C.Drive(0.5, -0.25), C.Stop(), C.Rest(), C.SetFilter("NERVOUS"), C.SetFilter(None)]
    for cmd in cmds:
        text = log.to_json(cmd)
        assert log.from_json(text, pet) == cmd
        assert parse_command(json.loads(text), pet) == cmd  # the page's own parser agrees
    assert log.from_json('{"tempo": ["BOB", 1.5]}', pet) == C.Tempo("BOB", 1.5)


@pytest.mark.parametrize("text, says", [
    ("{nope", "must be JSON"), ('{"select": 3}', "non-empty string"), ('{"tempo": ["BOB"]}', "tempo takes"),
    ('{"set": ["gaze.x", NaN]}', "NaN"), ('{"jump": 1}', "unknown command"),
])
def test_bad_commands_are_command_errors(pet, text, says):
    with pytest.raises(CommandError, match=says):
        log.from_json(text, pet)


def test_a_scene_as_timed_commands_renders_as_the_scene(pet):
    """What the conductor publishes for a scene, applied with command_at, gives the
    scene's own frames: robots following a show move as `render --scene` would."""
    n = int(30 * 20)
    want = Runtime(pet, rate=30, scene="demo").render_frames(n).values
    rt = Runtime(pet, rate=30)
    entries = [(t, log.to_json(cmd)) for t, cmd in log.scene_commands(pet, "demo")]
    assert len(entries) > 20
    warnings = []
    log.apply(rt, entries, warnings.append)
    assert warnings == []
    np.testing.assert_array_equal(rt.render_frames(n).values, want)


def test_command_at_a_future_time_acts_then(pet):
    a = Runtime(pet, rate=30)
    a.command_at(C.Select("HAPPY"), 1.0)
    b = Runtime(pet, rate=30)
    for _ in range(30):  # to t = 29/30 s
        b.step()
    b.command_at(C.Select("HAPPY"), 1.0)
    fa, fb = a.render_frames(90).values, np.array([b.step() for _ in range(60)])
    np.testing.assert_allclose(fa[30:], fb, atol=1e-9)
    assert not np.allclose(fa[30], fa[60])  # HAPPY moved it


def test_a_name_the_robot_lacks_is_skipped_with_a_warning(pet):
    rt = Runtime(pet, rate=30)
    warnings = []
    log.apply(rt, [(0.0, '{"select": "DANCING"}'), (0.0, '{"select": "HAPPY"}')], warnings.append)
    assert len(warnings) == 1 and "DANCING" in warnings[0]


def test_clock_sync_follows_an_offset_and_drifting_clock():
    """Local clock = true · (1 + 300 ppm) + 1234.5 s; the conductor's is true time.
    Each leg takes 0.2 ms + an exponential 0.5 ms, and a quarter of the samples
    have one leg delayed by a further ~30 ms (a loaded machine): the lowest-delay
    samples and the drift fit still put the estimate within 0.5 ms."""
    rng = np.random.default_rng(7)
    drift, off = 300e-6, 1234.5
    local = lambda true: true * (1 + drift) + off  # noqa: E731
    sync = ClockSync()
    errors = []
    for i in range(80):
        true = 10.0 + 0.1 * i
        out, back = 0.0002 + rng.exponential(0.0005), 0.0002 + rng.exponential(0.0005)
        if rng.random() < 0.25:
            if rng.random() < 0.5:
                out += rng.exponential(0.03)
            else:
                back += rng.exponential(0.03)
        t1, t2 = local(true), true + out
        t3 = t2 + 0.0001
        t4 = local(t3 + back)
        sync.add(t1, t2, t3, t4)
        if i >= 20:
            now = t4
            errors.append(sync.offset(now) - (true + out + 0.0001 + back - now))  # truth: conductor - local at t4
    assert sync.ready
    assert np.max(np.abs(errors)) < 5e-4, np.max(np.abs(errors))
    # conductor time 18.0 happens at local 18.0 · (1 + drift) + off (the estimate's sign is right)
    assert abs(sync.to_local(18.0, local(18.0)) - local(18.0)) < 5e-4


def test_clock_noise_is_not_taken_for_a_drift_and_low_delay_samples_weigh_most():
    """Two clocks that agree (one machine), replies delayed as on a loaded one: each leg
    0.3-1.5 ms, one direction slower for this robot (asymmetry biases each sample by half
    the difference). The estimate fits no drift out of that noise, and leans on the
    lowest-delay samples: within 0.2 ms where a sample's own bound is delay / 2 >= 0.3 ms."""
    rng = np.random.default_rng(3)
    sync = ClockSync()
    errors = []
    for i in range(120):
        t = 100.0 + 0.1 * i
        out, back = 0.0003 + rng.exponential(0.0006), 0.0003 + rng.exponential(0.0003)  # out slower: biased
        sync.add(t, t + out, t + out + 0.00005, t + out + 0.00005 + back)
        if i >= 30:
            now = t + out + 0.00005 + back
            errors.append(sync.offset(now))  # truth: 0
            assert sync._fit[2] == 0.0  # no drift made of noise
    assert np.median(np.abs(errors)) < 2e-4, np.median(np.abs(errors))
    assert sync.delay >= 6e-4  # every sample's own bound was >= 0.3 ms


def test_impossible_samples_are_ignored():
    sync = ClockSync()
    sync.add(5.0, 1.0, 1.0, 4.0)  # received before it was sent
    assert not sync.ready


def test_skew_is_the_spread_of_send_times_per_common_frame():
    def tr(frames, sent, follow):
        n = len(frames)
        return Trace(np.array(frames), np.array(frames) / 30, np.array(sent), np.full(n, 0.001), np.array(follow, bool),
                     np.zeros((n, 1)), ["A"])
    a = tr([0, 1, 2, 3], [10.0, 10.1, 10.2, 10.3], [1, 1, 1, 1])
    b = tr([1, 2, 3, 1], [10.102, 10.2, 10.301, 20.0], [1, 1, 0, 1])  # a rejoin: frame 1 again later
    assert followed(b) == {1: 3, 2: 1}
    np.testing.assert_allclose(skew([a, b]), [9.9, 0.0])
    np.testing.assert_allclose(skew([a, b], before=15.0), [0.002, 0.0])  # the first stretch only
    assert percentiles(np.zeros(0))[0] != percentiles(np.zeros(0))[0]  # NaN when empty


BLOCK = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == {name!r}:
            raise ImportError("{name} is blocked in this test")
sys.meta_path.insert(0, Block())
"""


def _blocked(name: str, code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK.format(name=name) + code], capture_output=True, text=True,
                          timeout=120)


def test_without_cyclonedds_show_and_join_say_install_the_extra(tmp_path, pet):
    path = tmp_path / "pet.plan"
    pet.save(path)
    for args in (["show", str(path), "--scene", "demo"], ["run", str(path), "--join", "band"]):
        r = _blocked("cyclonedds", f"from animotion.cli import main\nmain({args!r})")
        assert r.returncode == 1, r.stderr
        assert "install the `show` extra (pip install 'animotion[show]')" in r.stderr and "Traceback" not in r.stderr


def test_a_robot_joins_without_lark():
    pytest.importorskip("cyclonedds", reason="the `show` extra (cyclonedds) is not installed")
    r = _blocked("lark", "import animotion.cli.show, animotion.show.robot, animotion.show.conductor\n"
                         "assert 'lark' not in sys.modules and 'animotion.compiler' not in sys.modules\nprint('ok')")
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_join_with_a_scene_is_a_usage_error(tmp_path, pet):
    path = tmp_path / "pet.plan"
    pet.save(path)
    r = subprocess.run([sys.executable, "-m", "animotion", "run", str(path), "--join", "band", "--scene", "demo"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--join follows the show's commands" in r.stderr
