"""Shared fixtures: the reference platform, random poses inside its workspace, and the reference
platform with another current sensor."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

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


def reference_with_current_sensor(folder: Path, noise_a: float) -> Path:
    """The reference platform file with a current sensor of ``noise_a`` (A) rms and no
    quantization, written to ``folder``; its path."""
    text = (Path(__file__).resolve().parents[1] / "presets" / "reference.toml").read_text()
    text, n = re.subn(r"(?m)^current_noise_std = .*$", f"current_noise_std = {noise_a}", text)
    text, m = re.subn(r"(?m)^current_resolution = .*$", "current_resolution = 0.0", text)
    assert n == 1 and m == 1
    path = folder / "quiet.toml"
    path.write_text(text)
    return path


def load_bench(name: str) -> ModuleType:
    """The benchmark script ``benches/NAME.py`` as a module: tests that run its scenarios import
    them from there rather than copy them."""
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(name, root / "benches" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
