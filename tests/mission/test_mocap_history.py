import numpy as np

from swarmhive.mission.interface import MocapFrame
from swarmhive.mission.mocap_history import MocapHistory


def _frame(t, valid):
    n = len(valid)
    return MocapFrame(t, np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                      np.array(valid, dtype=bool))


def test_ready_once_every_drone_is_seen_and_not_while_a_capture_time_is_not_finite():
    history = MocapHistory(3)
    assert not history.ready
    history.add(_frame(0.00, [True, False, True]))
    assert not history.ready  # drone 1 never seen
    history.add(_frame(0.01, [False, True, False]))
    assert history.ready
    history.add(_frame(0.02, [False, False, False]))
    assert history.ready  # a frame that sees nobody leaves every drone's last pose
    history.add(_frame(float("nan"), [True, False, False]))
    assert not history.ready  # as np.isfinite(last_seen).all() says
    history.add(_frame(0.04, [True, False, False]))
    assert history.ready
