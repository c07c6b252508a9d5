"""The linearised strike-to-strike map (toe_env.bullet.step_map): shapes, and the walk
left in the state it was linearised at."""

import numpy as np

from toe_env.bullet.step_map import (
    INPUT_NAMES,
    STATE_NAMES,
    analyse,
    linearise,
    read_state,
    strike_states,
    tuned_walk,
)


def test_one_step_map_has_the_state_and_input_shapes_and_leaves_the_walk_unchanged():
    walk = tuned_walk()
    try:
        strike_states(walk, 3)
        before = read_state(walk, np.eye(3))
        m = linearise(walk, steps=1, check_half=False)
        after = read_state(walk, np.eye(3))
    finally:
        walk.close()
    n = len(STATE_NAMES)
    assert m.A.shape == (n, n) and m.B.shape == (n, 2) and m.x0.shape == m.x1.shape == (n,)
    assert np.all(np.isfinite(m.A)) and np.all(np.isfinite(m.B))
    assert np.array_equal(before, after)
    res = analyse(m, np.ones(n))
    assert len(res["modes"]) == n
    assert set(res["modes"][0]["projection_per_mm"]) == set(INPUT_NAMES[:2])
