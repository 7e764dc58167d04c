"""A joiner's runtime prepared while its clock sync gets ready (ShowRobot._prepare_join: the log
applied as it comes, caught up to just behind the show time the last clock sample gives) is the
runtime a join would have built from scratch: the same frames from the join on."""
import json

import numpy as np
import pytest

pytest.importorskip("cyclonedds")

from animotion.runtime.plan import Plan  # noqa: E402
from animotion.show import log  # noqa: E402
from animotion.show.robot import AHEAD_MARGIN, ShowRobot  # noqa: E402

from showkit import build_plans  # noqa: E402

LIVE = [{"look": [0.2, 0.7]}, {"select": "SAD", "level": 0.6}, {"look": [0.8, 0.3]}, {"release": "SAD"}]


@pytest.fixture(scope="module")
def show(tmp_path_factory):
    pet, band = build_plans(tmp_path_factory.mktemp("join"))
    entries = [(t, log.to_json(c)) for t, c in log.scene_commands(Plan.load(band), "band")]
    entries += [(1.05 + 1.5 * i, json.dumps(c)) for i, c in enumerate(LIVE)]  # live ones, in seq order
    return Plan.load(pet), dict(enumerate(entries))


def robot(plan: Plan, rate: float) -> ShowRobot:
    r = ShowRobot.__new__(ShowRobot)  # only the joining part: no DDS
    r.plan, r.rate, r.seed, r.filter, r.say = plan, rate, 3, None, print
    r.marks, r.session, r.epoch, r._joining = {}, 7, 100.0, None
    return r


def prepared(r: ShowRobot, entries: dict, show_time: float, arrived: int) -> None:
    """The frame loop's calls while the sync is not ready: the first `arrived` entries have come."""
    r.logs = {r.session: {k: entries[k] for k in range(arrived)}}
    r.announced = arrived
    r._conductor_at = (r.epoch + show_time, 50.0)  # a clock sample read at local time 50
    for i in range(6):
        r._prepare_join(50.0 + 0.001 * i)


def frames(rt, frame: int, n: int = 40) -> np.ndarray:
    rt.catch_up(frame)
    return np.array([rt.step() for _ in range(n)])


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_a_prepared_join_sends_the_frames_a_fresh_one_does(show, rate):
    plan, entries = show
    r = robot(plan, rate)
    prepared(r, entries, 8.0, len(entries) - 2)  # two entries come after the preparation
    session, rt, applied = r._joining
    assert applied == len(entries) - 2 and "ahead" in r.marks
    assert 8.0 - AHEAD_MARGIN - 0.3 <= rt.time <= 8.0 - AHEAD_MARGIN  # caught up, behind the sample's show time
    late = {k: (8.0 + 0.05 * k / len(entries), text) for k, (_, text) in entries.items()}  # the two: after it
    whole = {**{k: entries[k] for k in range(applied)}, **{k: late[k] for k in range(applied, len(entries))}}
    joined = r._joined_runtime(whole)
    assert joined is rt and r._joining is None  # the prepared one, the rest applied
    fresh = r._fresh()
    log.apply(fresh, [whole[k] for k in sorted(whole)], print)
    due = int(8.2 * rate)
    np.testing.assert_array_equal(frames(joined, due), frames(fresh, due))


def test_an_entry_for_a_time_the_prepared_runtime_passed_gets_a_fresh_one(show):
    # delayed beyond the margin and the lead: every other robot applied it at its time, so this one does too
    plan, entries = show
    r = robot(plan, 100.0)
    prepared(r, entries, 8.0, len(entries) - 1)
    _, rt, _ = r._joining
    whole = dict(entries)
    whole[len(entries) - 1] = (rt.time - 0.5, json.dumps({"look": [0.9, 0.1]}))
    joined = r._joined_runtime(whole)
    assert joined is not rt
    fresh = r._fresh()
    log.apply(fresh, [whole[k] for k in sorted(whole)], print)
    np.testing.assert_array_equal(frames(joined, 820), frames(fresh, 820))


def test_a_new_conductor_session_is_prepared_afresh(show):
    plan, entries = show
    r = robot(plan, 30.0)
    prepared(r, entries, 5.0, len(entries))
    old = r._joining[1]
    r.session = 8
    prepared(r, entries, 0.5, 3)
    assert r._joining[0] == 8 and r._joining[1] is not old and r._joining[2] == 3


def test_a_runtime_built_while_no_conductor_is_seen_is_taken_for_the_join(show):
    plan, entries = show
    r = robot(plan, 100.0)
    r.following, r.session = False, None
    r.conductor_alive = lambda now: False  # discovery still going on: the frame loop's update builds one
    r.update(0.0)
    ahead = r._joining[1]
    assert r._joining[0] is None and ahead.frame == 0
    r.session = 7
    prepared(r, entries, 8.0, len(entries))
    assert r._joining[0] == 7 and r._joining[1] is ahead and r._joining[2] == len(entries)
    assert r._joined_runtime(dict(entries)) is ahead


def test_an_entry_arriving_for_a_time_the_preparation_passed_starts_it_afresh(show):
    # the log's entries come in seq order; one delayed past the margin and the lead while the sync is
    # not ready must not go into a runtime already stepped past its time (it would act late there only)
    plan, entries = show
    r = robot(plan, 100.0)
    prepared(r, entries, 8.0, len(entries) - 1)
    _, stepped, _ = r._joining
    late = dict(entries)
    late[len(entries) - 1] = (stepped.time - 0.5, json.dumps({"look": [0.9, 0.1]}))
    r.logs = {r.session: late}
    r.announced = len(late)
    r._prepare_join(50.01)
    assert r._joining[1] is not stepped and r._joining[2] == len(late)
    joined = r._joined_runtime(late)
    fresh = r._fresh()
    log.apply(fresh, [late[k] for k in sorted(late)], print)
    np.testing.assert_array_equal(frames(joined, 820), frames(fresh, 820))
