"""Small hostile `dqn:` checkpoints and `sb3:` zips (docs/rules.md section 8): metadata that
claims a huge network, tensors that claim more values than the file stores, pickled code. Each
is refused with one line, exit 2, before any network is built: memory stays low."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app

torch = pytest.importorskip("torch")
from arena_cli.base.errors import CheckpointError  # noqa: E402
from arena_cli.learn.dqn import checkpoint  # noqa: E402
from arena_cli.learn.dqn.network import QNetwork  # noqa: E402
from tests.helpers import invoke, one_error_line  # noqa: E402
from tests.test_dqn import META  # noqa: E402

runner = CliRunner()
SHIPPED_ZIP = Path(__file__).parent.parent / "policies" / "checkpoints" / "ppo-stop.zip"


class BuiltABigLayer(BaseException):
    """Raised where a big layer would be allocated: not an Exception, so no loader hides it."""


@pytest.fixture
def no_big_layers(monkeypatch):
    """Fail the test, without allocating, when a loader builds a large or a 1,000th layer."""
    built = []
    original = torch.nn.Linear.__init__

    def guarded(self, in_features, out_features, *args, **kwargs):
        built.append((in_features, out_features))
        if in_features * out_features > 10**7 or len(built) > 1000:
            raise BuiltABigLayer(f"nn.Linear({in_features}, {out_features}), layer {len(built)}")
        original(self, in_features, out_features, *args, **kwargs)

    monkeypatch.setattr(torch.nn.Linear, "__init__", guarded)
    return built


def save_dqn(path: Path, meta: dict, state: dict) -> Path:
    buffer = io.BytesIO()
    data = {"format": "arena-dqn", "format_version": 1, "meta": meta, "state_dict": state}
    torch.save(data, buffer)
    path.write_bytes(buffer.getvalue())
    return path


def expanded_state(hidden: list[int], n_out: int, prefix: str = "body", head: str = "head"):
    """Tensors of the shapes `hidden` asks for, each a view of one stored number (stride 0)."""
    state, width = {}, 8
    for i, size in enumerate(hidden):
        state[f"{prefix}.{2 * i}.weight"] = torch.zeros(1).expand(size, width)
        state[f"{prefix}.{2 * i}.bias"] = torch.zeros(1).expand(size)
        width = size
    state[f"{head}.weight"] = torch.zeros(1).expand(n_out, width)
    state[f"{head}.bias"] = torch.zeros(1).expand(n_out)
    return state


def small_state() -> dict:
    return QNetwork(8, 5, (16, 16), False).state_dict()


def sb3_zip(path: Path, policy_kwargs: dict, weights: bytes | None = None) -> Path:
    with zipfile.ZipFile(SHIPPED_ZIP) as z:
        data, shipped = json.loads(z.read("data")), z.read("policy.pth")
    data["policy_kwargs"] = policy_kwargs
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("policy.pth", shipped if weights is None else weights)
    return path


def refused(spec: str, tmp_path: Path) -> str:
    out = tmp_path / "o"
    result = runner.invoke(app, ["run", "--blue", spec, "--red", "stop", "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and not out.exists()
    lines = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(lines) == 1, result.output
    return lines[0]


def test_dqn_metadata_that_claims_a_bigger_network_than_its_weights(tmp_path, no_big_layers):
    path = save_dqn(tmp_path / "m.pt", {**META, "hidden": [30000, 30000]}, small_state())
    line = refused(f"dqn:{path}", tmp_path)
    assert "does not match its stored weights" in line and "body.0.weight" in line, line


def test_dqn_tensors_that_claim_more_values_than_the_file_stores(tmp_path, no_big_layers):
    hidden = [65536] * 32
    path = save_dqn(tmp_path / "m.pt", {**META, "hidden": hidden}, expanded_state(hidden, 5))
    assert path.stat().st_size < 100_000
    line = refused(f"dqn:{path}", tmp_path)
    assert "claim" in line and "values" in line and "the file stores" in line, line


def test_a_checkpoint_whose_zip_members_are_compressed_is_refused_unread(tmp_path):
    """torch.load inflates a compressed member: 40 MB from a file of about 60 KB here."""
    plain = save_dqn(tmp_path / "plain.pt", META, {**small_state()})
    buffer = io.BytesIO()
    data = {"format": "arena-dqn", "meta": META, "state_dict": small_state()}
    torch.save({**data, "pad": torch.zeros(10_000_000)}, buffer)
    path = tmp_path / "m.pt"
    with zipfile.ZipFile(buffer) as src, zipfile.ZipFile(path, "w") as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info.filename), zipfile.ZIP_DEFLATED)
    assert path.stat().st_size < 200_000
    line = refused(f"dqn:{path}", tmp_path)
    assert "compressed" in line and "40,0" in line and "refused unread" in line, line
    checkpoint.load(plain)  # what torch.save writes passes


def test_a_shape_check_accepts_every_model_arena_trains():
    from arena_cli.learn.dqn.network import parameter_shapes

    for n_actions, hidden, dueling in ((5, (16,), False), (25, (8, 4, 2), True)):
        built = QNetwork(8, n_actions, hidden, dueling).state_dict()
        assert parameter_shapes(8, n_actions, hidden, dueling) == {
            k: tuple(v.shape) for k, v in built.items()
        }


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
@pytest.mark.parametrize("code", ["os.system", "print", "a whole module"])
def test_a_checkpoint_with_pickled_code_is_refused_for_safety_not_called_damaged(tmp_path, code):
    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",)) if code == "os.system" else (print, ("pwned",))

    path = tmp_path / "evil.pt"
    if code == "a whole module":
        torch.save(QNetwork(8, 5, (4,), False), path)
    else:
        torch.save({"format": "arena-dqn", "meta": Evil()}, path)
    line = refused(f"dqn:{path}", tmp_path)
    assert "refused for safety" in line and "pickled code" in line, line
    assert "damaged" not in line and "truncated" not in line, line


def test_a_truncated_checkpoint_is_still_called_damaged(tmp_path):
    path = save_dqn(tmp_path / "m.pt", META, small_state())
    path.write_bytes(path.read_bytes()[:-200])
    with pytest.raises(CheckpointError, match="damaged or truncated"):
        checkpoint.load(path)


def test_sb3_net_arch_that_claims_a_bigger_network_than_its_weights(tmp_path, no_big_layers):
    pytest.importorskip("stable_baselines3")
    path = sb3_zip(tmp_path / "m.zip", {"net_arch": [30000, 30000]})
    line = refused(f"sb3:{path}", tmp_path)
    assert "net_arch" in line and "the file stores" in line, line


@pytest.mark.parametrize(
    "net_arch",
    [[1] * 100_000, [1 << 20], {"pi": [16], "qf": [16]}, {"pi": [16] * 33}, [-3], "big", [1.5]],
)
def test_sb3_net_arch_outside_the_limits_is_refused_unbuilt(tmp_path, no_big_layers, net_arch):
    pytest.importorskip("stable_baselines3")
    path = sb3_zip(tmp_path / "m.zip", {"net_arch": net_arch})
    line = refused(f"sb3:{path}", tmp_path)
    assert "net_arch" in line and "at most 32 layers" in line, line


def test_sb3_weights_that_claim_more_values_than_the_file_stores(tmp_path, no_big_layers):
    pytest.importorskip("stable_baselines3")
    hidden = [20000, 20000]
    state = expanded_state(hidden, 10, "mlp_extractor.policy_net", "action_net")
    buffer = io.BytesIO()
    torch.save(state, buffer)
    path = sb3_zip(tmp_path / "m.zip", {"net_arch": hidden}, buffer.getvalue())
    line = refused(f"sb3:{path}", tmp_path)
    assert "claim" in line and "the file stores" in line, line


def test_hostile_files_are_refused_in_little_memory(tmp_path):
    """End to end, in a process limited to 1.5 GB of address space: each file is refused with
    its own reason (not an allocation failure), and the peak stays under 1 GB."""
    pytest.importorskip("stable_baselines3")
    files = [
        save_dqn(tmp_path / "meta.pt", {**META, "hidden": [30000, 30000]}, small_state()),
        save_dqn(tmp_path / "wide.pt", {**META, "hidden": [65536] * 32}, small_state()),
        sb3_zip(tmp_path / "arch.zip", {"net_arch": [30000, 30000]}),
        sb3_zip(tmp_path / "deep.zip", {"net_arch": [65536] * 32}),
    ]
    script = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1536 << 20, resource.RLIM_INFINITY))\n"
        "from arena_cli.learn.dqn import checkpoint\n"
        "from arena_cli.base.errors import CheckpointError\n"
        "from policies.sb3 import load_model\n"
        "from pathlib import Path\n"
        "for name in sys.argv[1:]:\n"
        "    try:\n"
        "        (load_model if name.endswith('.zip') else checkpoint.load)(Path(name))\n"
        "        print('LOADED', name)\n"
        "    except CheckpointError as exc:\n"
        "        print('REFUSED', exc)\n"
        # VmHWM, not ru_maxrss: Linux keeps the forking parent's ru_maxrss across exec
        "hwm = [x for x in open('/proc/self/status') if x.startswith('VmHWM')][0]\n"
        "print('PEAK_KB', hwm.split()[1])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, *map(str, files)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).parent.parent,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    refusals = [x for x in lines if x.startswith("REFUSED")]
    assert len(refusals) == len(files), done.stdout
    assert not any("allocate" in x for x in refusals), done.stdout
    peak_kb = int(lines[-1].split()[1])
    assert peak_kb < 1_000_000, peak_kb


def test_train_refuses_a_layer_its_checkpoint_could_not_load(tmp_path):
    out = tmp_path / "m.pt"
    args = ["train", "--hidden", "70000", "--steps", "10", "--out", str(out), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and not out.exists(), result.output
    assert "1 to 65,536 units" in result.output, result.output


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_junk_is_not_a_checkpoint_and_code_is_refused_for_safety(tmp_path):
    import pickle

    from arena_cli.base.errors import CheckpointError
    from arena_cli.learn.dqn import checkpoint

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    cases = {
        "junk.pt": np.random.default_rng(0).bytes(500),
        "text.pt": b"hello",
        "empty.pt": b"",
        "evil.pt": pickle.dumps(Evil()),
        "plain.pt": pickle.dumps({"a": 1}),
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(CheckpointError) as info:
            checkpoint.load(tmp_path / name)
        safety = "refused for safety" in str(info.value)
        assert safety == (name == "evil.pt"), (name, str(info.value))
        if not safety:
            assert "not a checkpoint" in str(info.value)


def test_an_sb3_zip_that_unpacks_to_gigabytes_is_refused_unread(tmp_path):
    pytest.importorskip("stable_baselines3")
    path = tmp_path / "bomb.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("data", b"{" + b" " * (20 * 2**20) + b"}")  # 20 MiB of blanks, 20 KiB zipped
        z.writestr("policy.pth", b"")
    assert path.stat().st_size < 2**20
    result = invoke("run", "--blue", f"sb3:{path}", "--red", "stop", "--out", str(tmp_path / "o"))
    assert result.exit_code == 2 and "its data unpacks to over" in one_error_line(result)


@pytest.mark.parametrize("damage", ["nan", "inf", "steps"])
def test_a_dqn_checkpoint_with_weights_or_counts_no_training_gives_is_refused(tmp_path, damage):
    # NaN weights played (every match a timeout) and passed check-policy; a NaN step count
    # passed check-policy and failed run as "describe() returned data that is not plain JSON"
    state, meta = small_state(), dict(META)
    if damage == "steps":
        meta["steps_trained"] = float("nan")
    else:
        state["head.bias"][0] = float(damage)
    path = save_dqn(tmp_path / "m.pt", meta, state)
    line = refused(f"dqn:{path}", tmp_path)
    assert ("steps_trained is not a count" if damage == "steps" else "NaN or infinity") in line
    checked = runner.invoke(app, ["check-policy", f"dqn:{path}"])
    assert checked.exit_code == 2, checked.output
