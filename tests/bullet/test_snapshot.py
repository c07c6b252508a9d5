"""Save / restore of a walk mid-walk (toe_env.bullet.snapshot): a restore followed by the
same pin commands reproduces the walk bit for bit, with trial steps in between, and the
simulator planner's episode is the episode of its own choices played without planning."""

import gymnasium as gym
import numpy as np

from agents.sim_planner import SimPlanner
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


def test_planner_episode_equals_its_choices_replayed_without_planning():
    env = gym.make("toe_env:TreadmillWalker-v0", launch_noise=0.05)
    planner = SimPlanner(toe=(0.0, 0.004), arch=(0.0, 0.0006), horizon=2)
    try:
        obs, info = env.reset(seed=1_000_003)
        planner.reset(env)
        actions, planned = [], [obs]
        for _ in range(5):
            actions.append(planner.act(obs, info))
            obs, _, term, _, info = env.step(actions[-1])
            planned.append(obs)
            if term:
                break
        replayed = [env.reset(seed=1_000_003)[0]]
        for a in actions:
            replayed.append(env.step(a)[0])
    finally:
        env.close()
    assert np.array_equal(np.array(planned), np.array(replayed))
