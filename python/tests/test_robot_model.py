"""The robot file loads on its own with MuJoCo's own Python bindings, as MuJoCo users load a robot."""

from pathlib import Path

import mujoco
import numpy as np

ROBOT = Path(__file__).resolve().parents[2] / "mjcf" / "robot" / "darko.xml"
# the Panda's published joint limits (rad)
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
QD_MAX = [2.175] * 4 + [2.61] * 3


def test_the_robot_file_alone_has_its_limits_in_radians():
    model = mujoco.MjModel.from_xml_path(str(ROBOT))
    for i in range(7):
        joint = model.joint(f"joint{i + 1}")
        np.testing.assert_allclose(joint.range, [Q_MIN[i], Q_MAX[i]], err_msg=f"joint{i + 1}")
        actuator = model.actuator(f"joint{i + 1}")
        np.testing.assert_allclose(actuator.ctrlrange, [-QD_MAX[i], QD_MAX[i]])
        assert model.dof_damping[joint.dofadr[0]] == 0.0, "the servos damp the arm"
    np.testing.assert_allclose(model.joint("cam_pan").range, [-2.0, 2.0])


def test_a_saturated_command_reaches_the_velocity_limit_in_the_robot_file_alone():
    model = mujoco.MjModel.from_xml_path(str(ROBOT))
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    joint, actuator = model.joint("joint1"), model.actuator("joint1")
    data.qpos[joint.qposadr[0]] = Q_MIN[0] + 0.15
    data.act[model.actuator_actadr[actuator.id]] = Q_MIN[0] + 0.15
    peak = 0.0
    for _ in range(300):
        data.ctrl[actuator.id] = QD_MAX[0]
        mujoco.mj_step(model, data)
        peak = max(peak, data.qvel[joint.dofadr[0]])
    assert peak >= 0.95 * QD_MAX[0], peak
