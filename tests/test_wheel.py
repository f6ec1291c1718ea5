"""The installed, non-editable wheel ships the maps and the policies' data."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        pytest.fail(f"building the wheel failed:\n{done.stderr[-2000:]}")
    return next(out.glob("arena_cli-*.whl"))


def test_wheel_contains_every_package_and_asset(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for init in (ROOT / "arena_cli").rglob("__init__.py"):
        rel = init.relative_to(ROOT).as_posix()
        assert rel in names, f"{rel} is not in the wheel: list its package in pyproject.toml"
    for asset in (ROOT / "arena_cli" / "output" / "assets").iterdir():
        assert f"arena_cli/output/assets/{asset.name}" in names
    for shipped in ("icra2019.yaml", "icra2019-start.yaml", "open.yaml"):
        assert f"arena_cli/maps/{shipped}" in names
    assert "arena_cli/policies/astar.py" in names
    for model in ("model1", "model2", "model3"):
        if (ROOT / "policies" / "checkpoints" / f"{model}.pt").exists():
            assert f"arena_cli/policies/checkpoints/{model}.pt" in names


def test_installed_wheel_finds_the_shipped_maps(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    where = "import sysconfig; print(sysconfig.get_path('purelib'))"
    site = subprocess.run(
        [str(python), "-c", where], capture_output=True, text=True, check=True
    ).stdout.strip()
    zipfile.ZipFile(wheel).extractall(site)  # a wheel install is an unzip into site-packages
    # The dependencies come from the interpreter running the tests, which may itself be a
    # virtual environment (a venv's system_site_packages sees only the base interpreter's).
    # Plain paths in a .pth file are added after the wheel's folder, and the .pth files in them
    # (an editable install's finder) are not run, so the unzipped wheel is what is imported.
    outer = [p for p in sys.path if p.endswith("-packages") and Path(p).is_dir()]
    (Path(site) / "outer-dependencies.pth").write_text("".join(f"{p}\n" for p in outer))
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH"}}
    code = (
        "import arena_cli, sys\n"
        "from arena_cli.world.mapfile import load_map, shipped_maps\n"
        f"assert not arena_cli.__file__.startswith({str(ROOT)!r}), arena_cli.__file__\n"
        "assert {'icra2019', 'open'} <= set(shipped_maps())\n"
        "print(load_map('icra2019').free_cells)\n"
        "from typer.testing import CliRunner\n"
        "from arena_cli.cli.app import app\n"
        "r = CliRunner().invoke(app, ['run', '--blue', 'astar', '--red', 'stop', '--rounds', '1',"
        " '--matches', '3', '--out', 'o', '--quiet'])\n"
        "assert r.exit_code == 0, r.output\n"
    )
    done = subprocess.run(
        [str(python), "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "608"
