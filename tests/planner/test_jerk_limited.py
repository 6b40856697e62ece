"""ruckig moves: our vectorised evaluation of its phases against ruckig's own at_time."""

from __future__ import annotations

import numpy as np

from planner.jerk_limited import compute_jerk_limited_motion


def test_vectorised_samples_equal_ruckigs_at_time() -> None:
    rng = np.random.default_rng(1)
    for _ in range(30):
        dof = int(rng.integers(1, 6))
        motion = compute_jerk_limited_motion(
            rng.uniform(-1, 1, dof),
            rng.uniform(-1, 1, dof),
            rng.uniform(0.1, 1, dof),
            rng.uniform(0.5, 3, dof),
            rng.uniform(1, 20, dof),
        )
        t = np.linspace(-0.1, motion.duration_s + 0.1, 1001)  # beyond the ends: held
        position, velocity, acceleration = motion.sample(t)
        reference = np.array(
            [motion._trajectory.at_time(float(x)) for x in np.clip(t, 0, motion.duration_s)]
        )
        np.testing.assert_allclose(position, reference[:, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(velocity, reference[:, 1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(acceleration, reference[:, 2], rtol=0, atol=1e-12)
