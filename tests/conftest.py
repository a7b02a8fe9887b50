import json
from pathlib import Path

import numpy as np
import pytest

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
GOLDEN = Path(__file__).resolve().parent / "golden"


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite the golden files in tests/golden from the current output")


class GoldenMismatch(AssertionError):
    pass


def compare_golden(name: str, data: bytes, update: bool) -> None:
    """Byte-for-byte comparison with tests/golden/NAME (rewritten with --update-golden)."""
    path = GOLDEN / name
    if update:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        return
    if not path.exists():
        raise GoldenMismatch(f"{path} is missing; run pytest --update-golden (or make golden)")
    want = path.read_bytes()
    if want != data:
        at = next((k for k, (a, b) in enumerate(zip(want, data, strict=False)) if a != b), min(len(want), len(data)))
        raise GoldenMismatch(
            f"{name} differs from the golden file at byte {at} "
            f"(golden {len(want)} bytes, got {len(data)}); refresh with pytest --update-golden "
            "if the change is intended"
        )


@pytest.fixture
def golden(request):
    update = request.config.getoption("--update-golden")
    return lambda name, data: compare_golden(name, data, update)


def load_sample(name: str) -> dict:
    return json.loads((SAMPLES / f"{name}.json").read_text())


def _is_ring(value) -> bool:
    return isinstance(value[0][0], (int, float))


def sample_names() -> list[str]:
    """The one-ring samples (the ring pipeline's cases)."""
    return sorted(p.stem for p in SAMPLES.glob("*.json")
                  if all(_is_ring(v) for k, v in load_sample(p.stem).items() if k in ("source", "target")))


def shape_sample_names() -> list[str]:
    """The samples with holes or several parts."""
    return sorted(set(p.stem for p in SAMPLES.glob("*.json")) - set(sample_names()))


def star_polygon(rng: np.random.Generator, n: int, spread: float = 0.6) -> np.ndarray:
    """A random star-shaped (hence simple) counter-clockwise polygon."""
    angles = 2 * np.pi * (np.arange(n) + rng.uniform(0.05, 0.95, n)) / n
    radii = 1.0 + spread * rng.uniform(-1, 1, n)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def similarity(p: np.ndarray, degrees: float, scale: float, shift=(0.0, 0.0)) -> np.ndarray:
    t = np.deg2rad(degrees)
    m = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return scale * p @ m.T + np.asarray(shift)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path_factory, monkeypatch):
    """No test reads or writes the user's representation cache."""
    monkeypatch.setenv("POLYMORPH_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
