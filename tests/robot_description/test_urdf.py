"""The committed URDF: fresh, named as design.md says, and consistent with the closed form."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robot_description import DEFAULT_URDF_PATH, HybridRobot, build_urdf, load_geometry

LENGTH_TOLERANCE_M = 1e-12


def test_committed_urdf_is_generated_from_the_geometry() -> None:
    assert DEFAULT_URDF_PATH.read_text() == build_urdf(load_geometry()), (
        "hybrid5.urdf is stale: run `python -m robot_description`"
    )


def test_urdf_has_the_contract_names() -> None:
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF_PATH))
    assert list(model.names[1:]) == [
        "central_u1",
        "central_u2",
        "central_p",
        "wrist_1",
        "wrist_2",
    ]
    assert model.nq == 5
    for name in ["tool_tip"] + [f"leg{i}_{s}" for i in (1, 2, 3) for s in ("base", "platform")]:
        assert model.existFrame(name), name


def test_leg_lengths_equal_distances_between_urdf_anchor_frames() -> None:
    # Pinocchio on the URDF alone, no project code on this side.
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF_PATH))
    data = model.createData()
    robot = HybridRobot()
    rng = np.random.default_rng(7)
    q = rng.uniform(robot.joint_lower, robot.joint_upper, size=(200, 5))
    closed_form = robot.compute_actuators(q)[:, :3]
    for i in range(q.shape[0]):
        pin.framesForwardKinematics(model, data, q[i])
        for k in (1, 2, 3):
            base = data.oMf[model.getFrameId(f"leg{k}_base")].translation
            platform = data.oMf[model.getFrameId(f"leg{k}_platform")].translation
            np.testing.assert_allclose(
                np.linalg.norm(platform - base), closed_form[i, k - 1], atol=LENGTH_TOLERANCE_M
            )
