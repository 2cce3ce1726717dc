"""The stored networks are portable: no torch or pickle file in results/, numpy alone reads them, bit-exactly.

``cartpole_course.rl.io`` writes format 2 (a numpy ``.npz`` of the weights with
a JSON ``header``); the studies stored as torch files were rewritten by
``python -m cartpole_course.studies NAME --migrate-networks``.
"""

import json

import numpy as np
import pytest
import torch

from cartpole_course._results import RESULTS, load_results
from cartpole_course._validate import file_kind
from cartpole_course.rl.actor_critic import MLPPolicy, ValueNetwork
from cartpole_course.rl.io import FORMAT, convert_torch_file, load_policies, load_policy, save_policies, save_policy
from cartpole_course.rl.reinforce import PolicyNetwork

#: The studies that store networks, and the file that holds them.
NETWORK_FILES = {
    "balance": "policies.npz", "biased": "policies.npz", "oscillation": "policies.npz", "slide": "policies.npz",
    "slide_relu": "policies.npz", "variance": "policies.npz", "pg_width": "networks.npz", "ac_blog": "networks.npz",
    "ac_sensitivity": "networks.npz", "ac_ablation": "networks.npz", "pg_acrobot": "networks.npz",
    "pg_cartpole": "networks.npz",
}

STORED = sorted(p for p in RESULTS.rglob("*") if p.is_file())


def _bits(t) -> tuple:
    a = t.detach().cpu().contiguous().numpy() if isinstance(t, torch.Tensor) else np.asarray(t)
    return a.dtype.str, a.shape, a.tobytes()


def test_results_hold_files():
    assert len(STORED) > 50 and all((RESULTS / name).is_dir() for name in NETWORK_FILES)


@pytest.mark.parametrize("path", STORED, ids=lambda p: str(p.relative_to(RESULTS)))
def test_no_stored_file_is_a_torch_or_pickle_file(path):
    kind = file_kind(path)
    assert not kind.startswith(("a torch file", "a pickle")), f"{path}: {kind}"
    assert path.suffix not in (".pt", ".pth", ".pkl", ".pickle"), path


@pytest.mark.parametrize("path", [p for p in STORED if p.suffix == ".npz"], ids=lambda p: str(p.relative_to(RESULTS)))
def test_every_stored_npz_loads_without_pickle(path):
    with np.load(path, allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)


@pytest.mark.parametrize("study", sorted(NETWORK_FILES))
def test_stored_networks_load_with_numpy_alone(study):
    path = RESULTS / study / NETWORK_FILES[study]
    assert not (RESULTS / study / path.with_suffix(".pt").name).exists()
    with np.load(path, allow_pickle=False) as data:
        header = json.loads(data["header"].item())
        assert header["format"] == FORMAT and header["groups"]
        keys = []
        for group, entries in header["groups"].items():
            for i, entry in enumerate(entries):
                assert set(entry) == {"class", "spec", "params"} and entry["params"]
                for p in entry["params"]:
                    keys.append(f"{group}/{i}/{p}")
                    assert data[keys[-1]].dtype == np.float32
        assert sorted(keys) == sorted(set(data.files) - {"header"})
    # written as .npz by its run, or migrated from an older run's torch file, bit for bit
    integrity = load_results(study).summary["integrity"]
    if "migrated" in integrity:
        migrated = integrity["migrated"]
        assert migrated["bit_exact"] is True and list(migrated["files"].values()) == [NETWORK_FILES[study]]
    else:
        assert NETWORK_FILES[study] in integrity["files"], f"{study}: its run did not record {NETWORK_FILES[study]}"


@pytest.mark.parametrize("study", ["biased", "ac_blog"])
def test_stored_networks_load_as_the_arrays_numpy_reads(study):
    """The networks rebuilt by the loader hold exactly the stored arrays (NaN weights of a diverged seed too)."""
    path = RESULTS / study / NETWORK_FILES[study]
    with np.load(path, allow_pickle=False) as data:
        header = json.loads(data["header"].item())
        for group, entries in header["groups"].items():
            for i, net in enumerate(load_policies(path, group)):
                for name, t in net.state_dict().items():
                    assert _bits(t) == _bits(data[f"{group}/{i}/{name}"])


def _nets():
    g = torch.Generator().manual_seed(3)
    nets = [PolicyNetwork(4, generator=g), PolicyNetwork(6, hidden=7, extra_sigmoid_layer=True, activation="sigmoid",
                                                        generator=g), MLPPolicy(5, 3, hidden=(8, 8)), ValueNetwork(5)]
    with torch.no_grad():
        nets[2].weights[0][0, :3] = torch.tensor([float("nan"), float("inf"), -0.0])   # a diverged run's weights
    return nets


def test_save_and_load_round_trip_bit_exactly(tmp_path):
    nets = _nets()
    save_policies(nets[:2], tmp_path / "nets.npz", mlp=[nets[2]], value=[nets[3]])
    for group, want in (("policies", nets[:2]), ("mlp", nets[2:3]), ("value", nets[3:])):
        got = load_policies(tmp_path / "nets.npz", group)
        assert [type(n) for n in got] == [type(n) for n in want] and [n.spec() for n in got] == [n.spec() for n in want]
        for a, b in zip(got, want):
            sa, sb = a.state_dict(), b.state_dict()
            assert list(sa) == list(sb) and all(_bits(sa[k]) == _bits(sb[k]) for k in sb)
    save_policy(nets[2], tmp_path / "one.npz")
    one = load_policy(tmp_path / "one.npz")
    assert all(_bits(t) == _bits(nets[2].state_dict()[k]) for k, t in one.state_dict().items())
    # the same weights give the same bytes
    save_policies(nets[:2], tmp_path / "again.npz", mlp=[nets[2]], value=[nets[3]])
    assert (tmp_path / "again.npz").read_bytes() == (tmp_path / "nets.npz").read_bytes()


def test_a_converted_old_file_holds_the_original_weights(tmp_path):
    nets = _nets()
    entry = lambda n: {"class": type(n).__name__, "spec": n.spec(), "state_dict": n.state_dict()}  # noqa: E731
    torch.save({"format": 1, "groups": {"policies": [entry(n) for n in nets[:3]], "value": [entry(nets[3])]}},
               tmp_path / "old.pt")
    torch.save({"format": 1, **entry(nets[1])}, tmp_path / "one.pt")
    report = convert_torch_file(tmp_path / "old.pt", tmp_path / "new.npz")
    assert report["networks"] == 4 and report["tensors"] == sum(len(n.state_dict()) for n in nets)
    convert_torch_file(tmp_path / "one.pt", tmp_path / "one.npz")
    assert file_kind(tmp_path / "new.npz").startswith("a numpy .npz archive")
    old = torch.load(tmp_path / "old.pt", weights_only=True)["groups"]
    with np.load(tmp_path / "new.npz", allow_pickle=False) as data:
        for group, entries in old.items():
            for i, e in enumerate(entries):
                for name, t in e["state_dict"].items():
                    assert _bits(data[f"{group}/{i}/{name}"]) == _bits(t)
    for group, entries in old.items():   # and once rebuilt, old and new files give the same networks
        for a, b in zip(load_policies(tmp_path / "old.pt", group), load_policies(tmp_path / "new.npz", group)):
            assert all(_bits(t) == _bits(b.state_dict()[k]) for k, t in a.state_dict().items())
    one = load_policy(tmp_path / "one.npz").state_dict()
    assert all(_bits(t) == _bits(nets[1].state_dict()[k]) for k, t in one.items())
    with pytest.raises(FileExistsError, match="exists already"):
        convert_torch_file(tmp_path / "old.pt", tmp_path / "new.npz")
    with pytest.raises(ValueError, match="is of format 2 already"):
        convert_torch_file(tmp_path / "new.npz", tmp_path / "newer.npz")


def test_migration_converts_a_stored_study_and_seals_it_again(tmp_path):
    import shutil

    from cartpole_course.studies._migrate import migrate_networks

    nets = _nets()[:2]
    entry = lambda n: {"class": type(n).__name__, "spec": n.spec(), "state_dict": n.state_dict()}  # noqa: E731
    study = tmp_path / "biased"
    shutil.copytree(RESULTS / "biased", study)
    summary = json.loads((study / "summary.json").read_text())
    (study / "policies.npz").unlink()
    torch.save({"format": 1, "groups": {"biased": [entry(n) for n in nets]}}, study / "policies.pt")
    from cartpole_course.studies._study import seal

    before = seal(summary, study)   # as it was stored: the torch file, sealed (later, by --seal)
    before["integrity"]["sealed_later"] = summary["integrity"]["sealed_later"]
    (study / "summary.json").write_text(json.dumps(before, indent=1))
    assert not load_results("biased", tmp_path).integrity_problems()

    after = migrate_networks("biased", tmp_path)
    assert sorted(p.name for p in study.iterdir()) == ["biased.npz", "policies.npz", "summary.json"]
    stored = load_results("biased", tmp_path)
    assert stored.integrity_problems() == []
    assert after["integrity"]["summary"] == before["integrity"]["summary"]   # nothing else changed
    migrated = stored.summary["integrity"]["migrated"]
    assert migrated["files"] == {"policies.pt": "policies.npz"} and migrated["bit_exact"] is True
    assert migrated["command"] == "python -m cartpole_course.studies biased --migrate-networks"
    assert "sealed_later" in stored.summary["integrity"]
    for a, b in zip(load_policies(study / "policies.npz", "biased"), nets):
        assert all(_bits(t) == _bits(b.state_dict()[k]) for k, t in a.state_dict().items())
    with pytest.raises(ValueError, match=r"biased: nothing to migrate: .* holds no \.pt network file"):
        migrate_networks("biased", tmp_path)


def test_migration_refuses_a_study_whose_files_were_edited(tmp_path):
    import shutil

    from cartpole_course.studies._migrate import migrate_networks

    shutil.copytree(RESULTS / "biased", tmp_path / "biased")
    torch.save({"format": 1, "groups": {}}, tmp_path / "biased" / "policies.pt")   # not in the digests
    with pytest.raises(ValueError, match=r"do not match their digests.*policies\.pt: not listed in the digests"):
        migrate_networks("biased", tmp_path)
    assert (tmp_path / "biased" / "policies.pt").exists()
