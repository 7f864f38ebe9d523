"""Present Load as effort: XL430-W250 and MX-28 servos have Present Load (0.1 % of the stall torque) where the
others have Present Current. The real dynamixel-sdk against the emulated arm holding a pose against gravity;
the torque it must hold comes from MuJoCo's own inverse dynamics of the bundled model at the emulator's pose."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from servotween.hardware.backend import DynamixelBackend
from servotween.hardware.settings import BusSettings, ServoJoint
from servotween.sim.emulator import BusSetup, Emulator, ServoSpec
from servotween.sim.mjcf import load_model

from _dxl import ARM, TEST_SLACK_S

MODELS = ["XM430-W350", "XL430-W250", "MX-28", "XM430-W350", "XM430-W350", "XM430-W350"]
DIRECTION = [1, -1, 1, 1, 1, 1]                 # the shoulder's servo mounted the other way round
POSE = {"shoulder": math.radians(40), "elbow": math.radians(30)}


def gravity_torque(qpos: np.ndarray) -> np.ndarray:
    """The joint torques (N·m) that hold the bundled arm at rest at ``qpos``: MuJoCo's bias forces."""
    model, _ = load_model("builtin")
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return data.qfrc_bias.copy()


def test_load_is_reported_as_effort_and_current_only_where_the_servo_measures_it():
    servos = [ServoSpec(i + 1, m, j, 0.0, d) for i, (m, j, d) in enumerate(zip(MODELS, ARM, DIRECTION))]
    joints = [ServoJoint(j, i + 1, m, 0.0, d) for i, (m, j, d) in enumerate(zip(MODELS, ARM, DIRECTION))]
    with Emulator(servos, realtime=False, setup=BusSetup(initial=POSE)) as emu:
        b = DynamixelBackend(joints, BusSettings(emu.port), 100, slack_s=TEST_SLACK_S)
        b.open()
        try:
            caps = b.capabilities
            assert caps.effort and caps.effort_joints == (1, 2)            # XL430-W250, MX-28: Present Load
            assert caps.current and caps.current_joints == (0, 3, 4, 5)    # the XM430s: Present Current
            goal = b.read_state().position
            b.write_goals(goal)
            b.set_torque(True)
            for _ in range(300):                               # 1.5 s holding the pose against gravity, the
                b.write_goals(goal)                            # watchdog fed
                emu.advance(0.005)
                state = b.read_state()
            hold = gravity_torque(emu.physics.data.qpos)       # physics stands still from here on
            end = time.monotonic() + 10.0
            while time.monotonic() < end and not np.allclose(state.effort[[1, 2]], hold[[1, 2]], atol=0.05):
                b.write_goals(goal)                            # until the slow health reads come round
                state = b.read_state()
            # within static friction (0.03 N·m) and one load unit (0.1 % of 1.5 / 2.5 N·m) of what holds the arm
            assert abs(state.effort[1] - hold[1]) < 0.05, (state.effort, hold)
            assert abs(state.effort[2] - hold[2]) < 0.05, (state.effort, hold)
            assert state.effort[1] < -0.8 and state.effort[2] < -0.3       # a real load, in the joint's sense
            assert np.isnan(state.effort[[0, 3, 4, 5]]).all() and np.isnan(state.current[[1, 2]]).all()
            assert np.isfinite(state.current[[0, 3, 4, 5]]).all()
            assert emu.servo(2).regs.get("present_load") > 0               # the register: the servo's own sense
        finally:
            b.close()
