"""ViewSeeker: turn on the spot towards a familiar view when the inverse model is lost."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.demos import Demonstration
from hpsl.layers import Command, EventPrediction, Responsibility, RobotEvent, RunInfo
from hpsl.modules import SeekParams, ViewSeeker
from hpsl.modules.seek import best_rotation
from hpsl.robots.kompai import KompaiLike
from hpsl.testing import check_contract

ROBOT = KompaiLike()
INFO = RunInfo(layout=ROBOT.layout, dt=ROBOT.dt, laser_angles=ROBOT.laser_angles)
D = ROBOT.layout.dim
N = D - 2
RNG = np.random.default_rng(3)
#: a room seen from one heading: distinct ranges on every beam
VIEW = RNG.uniform(0.5, 6.0, N)


def demo(scans, speed=0.4, label="A"):
    """The teacher driving at ``speed`` past ``scans`` (the last one repeated: each view needs a next command)."""
    scans = np.vstack([scans, scans[-1:]])
    events = np.hstack([np.tile([speed, 0.0], (len(scans), 1)), scans])
    return Demonstration(label=label, events=events, layout=ROBOT.layout, rate=20.0)


def rotated(scan, k):
    """What the robot sees after turning by ``k`` beam spacings (left for k > 0): the
    beams turned in from behind see something unrelated."""
    out = np.full_like(scan, 7.5)
    lo, hi = max(0, -k), min(len(scan), len(scan) - k)
    out[lo:hi] = scan[lo + k:hi + k]
    return out


def trained(params=None, scans=(VIEW,)):
    seek = ViewSeeker(params)
    state = seek.new_state()
    seek.train(state, [demo(np.array(scans))])
    seek.start(state, INFO)
    return seek, state


def feed(scan, trust=0.0, tick=0, lam=(1.0, 0.0, 0.0)):
    return {"robot/event": RobotEvent(tick=tick, source="robot", event=np.concatenate([[0.3, 0.0], scan]), time=0.0),
            "inverse/command": Command(tick=tick, source="inverse", command=[0.0, 0.0], trust=trust),
            "observation/prediction": EventPrediction(
                tick=tick, source="observation", event=None, trust=0.0, observed=np.zeros(D),
                prior=None if lam is None else Responsibility(tick=tick, source="context", contexts=("A", "B", "C"),
                                                              lam=lam))}


def test_best_rotation_finds_the_turn_that_restores_the_view():
    eps = np.asarray(ROBOT.layout.eps)[2:]
    for k in (-6, -2, 3, 7):
        seen = rotated(VIEW, -k)   # the robot is turned -k beams away from the demonstrated heading
        shifts, best = best_rotation((VIEW / eps)[None], seen / eps, 10, 8)
        assert shifts[int(np.argmax(best))] == k
        assert best.max() == pytest.approx(1.0)


def test_it_turns_towards_the_familiar_view_and_stops_when_it_faces_it():
    p = SeekParams(patience=3, cooldown=5)
    seek, state = trained(p)
    scan = rotated(VIEW, 5)        # the view is 5 beams to the right: turn right (omega < 0)
    out = [seek.step(state, t, feed(scan, tick=t))["seek/command"] for t in range(4)]
    assert [c.trust for c in out[:2]] == [0.0, 0.0]           # patience
    assert out[3].trust > 0 and out[3].command[0] == 0.0 and out[3].command[1] < 0
    assert out[2].command[1] == out[3].command[1]
    # facing it: the seek ends, and it keeps quiet for the cooldown
    quiet = [seek.step(state, t, feed(VIEW, tick=t))["seek/command"] for t in range(4, 10)]
    assert all(c.trust == 0.0 and not np.any(c.command) for c in quiet)


def test_it_turns_left_for_a_view_on_the_left():
    seek, state = trained(SeekParams(patience=1))
    c = seek.step(state, 0, feed(rotated(VIEW, -4)))["seek/command"]
    assert c.trust > 0 and c.command[1] > 0


def test_it_keeps_quiet_while_the_inverse_model_has_an_answer_or_nothing_is_familiar():
    seek, state = trained(SeekParams(patience=1))
    assert seek.step(state, 0, feed(rotated(VIEW, 5), trust=0.4))["seek/command"].trust == 0.0
    strange = RNG.uniform(0.5, 6.0, N)
    seek, state = trained(SeekParams(patience=1))
    assert seek.step(state, 0, feed(strange))["seek/command"].trust == 0.0


def test_it_seeks_only_the_views_of_the_decided_behavior():
    other = RNG.uniform(0.5, 6.0, N)
    seek = ViewSeeker(SeekParams(patience=1, cooldown=0))
    state = seek.new_state()
    seek.train(state, [demo(VIEW[None], label="A"), demo(other[None], label="B")])
    seek.start(state, INFO)
    scan = rotated(VIEW, 5)
    assert seek.step(state, 0, feed(scan, lam=(0.45, 0.1, 0.45)))["seek/command"].trust == 0.0  # undecided
    assert seek.step(state, 1, feed(scan, lam=(0.0, 1.0, 0.0)))["seek/command"].trust == 0.0   # B's views: none fits
    assert seek.step(state, 2, feed(scan, lam=(0.0, 0.0, 1.0)))["seek/command"].trust == 0.0   # C: no views at all
    assert seek.step(state, 3, feed(scan, lam=(0.9, 0.1, 0.0)))["seek/command"].command[1] < 0  # A's: turn right
    free = ViewSeeker(SeekParams(patience=1), prediction_topic=None)
    assert [i.topic.name for i in free.inputs] == ["robot/event", "inverse/command"]
    st = free.new_state()
    free.train(st, [demo(VIEW[None], label="A"), demo(other[None], label="B")])
    free.start(st, INFO)
    assert free.step(st, 0, feed(scan, lam=(0.4, 0.3, 0.3)))["seek/command"].command[1] < 0  # every view, always
    assert seek.step(state, 4, feed(scan, lam=None))["seek/command"].command[1] < 0  # no layer above: every view


def test_beam_order_decides_the_turn_and_a_non_differential_drive_is_refused():
    import attrs

    seek, state = trained(SeekParams(patience=1))
    seek.start(state, attrs.evolve(INFO, laser_angles=INFO.laser_angles[::-1]))  # beams listed right to left
    assert seek.step(state, 0, feed(rotated(VIEW, 5)))["seek/command"].command[1] > 0
    with pytest.raises(ValueError, match="in order"):
        seek.start(state, attrs.evolve(INFO, laser_angles=np.r_[INFO.laser_angles[1:], INFO.laser_angles[:1]]))
    with pytest.raises(ValueError, match="differential drive"):
        seek.start(state, attrs.evolve(INFO, layout=attrs.evolve(ROBOT.layout, n_action=3)))


def test_a_seek_gives_up_after_max_turn_ticks():
    seek, state = trained(SeekParams(patience=1, max_turn_ticks=3, cooldown=2))
    scan = rotated(VIEW, 6)
    trusts = [seek.step(state, t, feed(scan, tick=t))["seek/command"].trust for t in range(7)]
    assert trusts[:4] == [trusts[0]] * 4 and trusts[0] > 0 and trusts[4:6] == [0.0, 0.0]


def test_training_keeps_one_view_per_change_from_which_the_teacher_drove_on():
    seek, state = trained(scans=[VIEW] * 5 + [VIEW + 2.0] * 3)
    assert state.views.shape == (2, N)
    stop = demo(np.array([VIEW + 1.0]), speed=0.0)   # a final stop facing something: not a view to seek
    seek.train(state, [demo(np.array([VIEW])), stop])
    assert state.views.shape == (1, N) and np.allclose(state.views[0] * np.asarray(ROBOT.layout.eps)[2:], VIEW)
    with pytest.raises(ValueError, match="drives forward"):
        seek.train(state, [stop])


def test_seeks_that_lead_nowhere_wait_longer_each_time():
    seek, state = trained(SeekParams(patience=1, cooldown=4, backoff=2.0))
    away, t = rotated(VIEW, 5), 0

    def step(scan, trust=0.0):
        nonlocal t
        t += 1
        return seek.step(state, t, feed(scan, trust, tick=t))["seek/command"].trust

    assert step(away) > 0           # a seek starts at once (patience 1)
    quiet_runs = []
    for _ in range(3):
        assert step(VIEW) == 0.0    # facing the view: the seek ends, PSL still has no answer
        n = 0
        while step(away) == 0.0:    # quiet, then the next seek
            n += 1
        quiet_runs.append(n)
    assert quiet_runs == [8, 16, 32]
    step(away, trust=0.5)           # the inverse model answers: the count starts over
    assert state.failed == 0


def test_contract_and_bad_input():
    report = check_contract(ViewSeeker(SeekParams(patience=1)), lambda t: feed(rotated(VIEW, t % 7 - 3), tick=t),
                            demonstrations=[demo(np.array([VIEW, VIEW + 1.0]))], info=INFO, ticks=12)
    assert report.steps == 12
    with pytest.raises(ValueError, match="patience"):
        SeekParams(patience=-1)
    with pytest.raises(ValueError, match="familiar"):
        SeekParams(familiar=0.0)
    with pytest.raises(ValueError, match="not been trained"):
        s = ViewSeeker()
        st = s.new_state()
        s.start(st, INFO)
        s.step(st, 0, feed(VIEW))
