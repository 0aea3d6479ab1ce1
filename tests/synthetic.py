"""A synthetic sensordata layout shared by the reward tests (no physics).

Columns: force(3) torque(3) ft quat(4) gap_l(2) gap_r(2) touch_l(2) touch_r(2) obj(1).
"""
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import SensorLayout, Thresholds

TM = Timing(approach=10, close=10, settle=10, waypoints=4, record_every=5)
LAY = SensorLayout(force=(0, 1, 2), torque=(3, 4, 5), ft_quat=(6, 7, 8, 9), gap_l=(10, 11), gap_r=(12, 13),
                   touch_l=(14, 15), touch_r=(16, 17), obj=(18,), payload_force=(0.0, 0.0, 0.0),
                   payload_com=(0.0, 0.0, 0.0))
TH = Thresholds(low_force=1.0, high_force=20.0, min_gap_l=0.01, min_gap_r=0.01, min_touch=0.5)


def trace(force_z, start: int = 0) -> np.ndarray:
    """Sensordata ``(R, 19)`` of a held grasp (identity sensor frame, fingers apart and
    touching) with world-frame ``force_z`` per record from record ``start`` on, 0 before."""
    R = TM.nrecord
    sd = np.zeros((R, 19), np.float32)
    sd[:, 6] = 1.0
    sd[:, 10:14] = 0.02
    sd[:, 14:18] = 5.0
    sd[:, 2] = np.asarray(force_z) * (np.arange(R) >= start)
    sd[:, 18] = np.linspace(0, 1, R)
    return sd
