"""Save / restore of a walk mid-walk (toe_env.bullet.snapshot): a restore puts back the
state and bookkeeping exactly; on the tuned walk, with trial steps between the save and
the restore, the same pin commands then reproduce the walk bit for bit; the simulator
planner's episodes repeat exactly from the same seed. (A restore does not bring back
every contact cache: the snapshot module's docstring says where that shows.)"""

import copy
import os

import numpy as np

from agents.sim_planner import SimPlanner, make_task_env
from toe_env.bullet import snapshot
from toe_env.bullet.step_map import read_state, tuned_walk

COMMANDS = [(0.0, 0.0), (0.002, 0.0), (0.0, 0.0005), (0.02, 0.02), (0.0, 0.0), (0.001, 0.0)]


def _walk(walk, cmds):
    out = []
    for c in cmds:
        walk.command_swing_pins(*c)
        r = walk.step()
        out.append(np.concatenate([read_state(walk, np.eye(3)), walk.pin_heights(),
                                   [r.step_time, r.step_length, walk.time, walk.steps]]))
        if r.event == "fall":
            break
    return np.array(out)


def test_restore_then_same_commands_is_bit_identical_to_a_walk_never_saved():
    plain = tuned_walk()
    try:
        ref = _walk(plain, COMMANDS)
    finally:
        plain.close()
    walk = tuned_walk()
    try:
        head = _walk(walk, COMMANDS[:2])
        snap = snapshot.save(walk)
        for trial in ([(0.02, 0.02)] * 3, [(0.0, 0.0), (0.004, 0.0006)], [(0.0, 0.0)] * 2):
            _walk(walk, trial)
            snapshot.restore(walk, snap)
        tail = _walk(walk, COMMANDS[2:])
        snapshot.discard(walk, snap)
    finally:
        walk.close()
    assert np.array_equal(ref, np.concatenate([head, tail]))


def test_restore_puts_back_the_state_and_the_bookkeeping_exactly():
    walk = tuned_walk()
    try:
        _walk(walk, COMMANDS[:2])
        before = read_state(walk, np.eye(3))
        books = copy.deepcopy({k: getattr(walk, k) for k in snapshot.WALK_FIELDS})
        snap = snapshot.save(walk)
        _walk(walk, [(0.02, 0.02)] * 2)
        snapshot.restore(walk, snap)
        snapshot.discard(walk, snap)
        assert np.array_equal(before, read_state(walk, np.eye(3)))
        assert books == {k: getattr(walk, k) for k in snapshot.WALK_FIELDS}
    finally:
        walk.close()


def test_planner_episodes_repeat_exactly_from_the_same_seed():
    runs = []
    for _ in range(2):
        env = make_task_env("TreadmillWalker-v1")
        planner = SimPlanner(toe=(0.0, 0.004), arch=(0.0, 0.0006), horizon=2)
        try:
            obs, info = env.reset(seed=1_000_003)
            planner.reset(env)
            trace = [obs]
            for _ in range(5):
                action = planner.act(obs, info)
                # the action lands on the candidate chosen, under the id's relative action
                np.testing.assert_allclose(env.unwrapped.interface.heights_from_action(action),
                                           planner.last_choice, atol=1e-9)
                obs, _, term, _, info = env.step(action)
                trace.append(obs)
                if term:
                    break
            runs.append((np.array(trace), planner.rollout_steps))
        finally:
            env.close()
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]


def test_fresh_restores_give_the_same_world_whatever_ran_before():
    walk = tuned_walk()
    try:
        _walk(walk, [(0.0, 0.0)] * 2)
        snap = snapshot.save(walk, fresh=True)
        tails = []
        for trial in ([(0.02, 0.02)] * 2, [(0.0, 0.0)], [(0.004, 0.0006)] * 3):
            snapshot.restore(walk, snap)
            _walk(walk, trial)
            snapshot.restore(walk, snap)
            tails.append(_walk(walk, [(0.0, 0.0)] * 3))
        snapshot.discard(walk, snap)
        assert snap.path is not None and not os.path.exists(snap.path)
    finally:
        walk.close()
    assert len(tails[0]) == 3
    assert np.array_equal(tails[0], tails[1]) and np.array_equal(tails[0], tails[2])
