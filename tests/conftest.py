"""Shared fixtures: the reference platform and random poses inside its workspace."""

from __future__ import annotations

import numpy as np
import pytest

import stewart


@pytest.fixture(scope="session")
def platform() -> stewart.Platform:
    return stewart.load_platform("reference")


def random_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and rotations near home: |x|,|y| <= 0.2 m, z in [1.45, 1.85] m, tilt <= 0.2 rad."""
    pos = np.column_stack(
        [rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), rng.uniform(1.45, 1.85, n)]
    )
    # Tilt of up to 0.2 rad about any horizontal axis (phi), and a net yaw phi + psi of up to
    # 0.3 rad: ZXZ angles spread over the workspace near home.
    phi = rng.uniform(-np.pi, np.pi, n)
    euler = np.column_stack([phi, rng.uniform(0.0, 0.2, n), -phi + rng.uniform(-0.3, 0.3, n)])
    return pos, stewart.euler_zxz_to_rotation(euler)
