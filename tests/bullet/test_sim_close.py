"""BulletSim.client after close(): one clear error, not an AttributeError on None."""

import pytest

from toe_env.bullet.sim import BulletSim


def test_client_after_close_raises_clear_error():
    sim = BulletSim()
    assert sim.connected
    sim.client.getNumBodies()  # the live client
    sim.close()
    sim.close()  # safe twice
    assert not sim.connected
    with pytest.raises(RuntimeError, match="the simulator is closed"):
        _ = sim.client
