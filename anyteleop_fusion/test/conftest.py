import numpy as np
import pytest

from anyteleop_ros.testing import shared_data


@pytest.fixture(scope='session')
def human_keypoints():
    """(621, 21, 3) real right-hand keypoints in the wrist frame (../shared/data)."""
    return np.load(shared_data('human_joint_right.npz'))['keypoints']
