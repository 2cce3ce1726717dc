"""Bad inputs to the package's loaders and constructors: each is refused on entry, naming the culprit.

Three kinds (the fourth, unknown names, is tested with ``load_results``): a damaged or
foreign file (the message names the file, what was expected and what was found),
arrays that do not fit each other, and values outside a documented range.
Damaged files are made in ``tmp_path`` from small real ones: truncated, text, the
wrong kind.
"""

import math

import numpy as np
import pytest
import torch

from cartpole_course import CartPoleParams
from cartpole_course._validate import check_file_kind, file_kind
from cartpole_course.lqr_trees import LQRTree, TreeFileError, TreePolicy, build_tree
from cartpole_course.lqr_trees_build import run_tree
from cartpole_course.lqr_trees_plan import EnergyPlanner
from cartpole_course.lqr_trees_tvlqr import goal_lqr
from cartpole_course.rl import load_policies, load_policy, save_policies, save_policy
from cartpole_course.rl.actor_critic import MLPPolicy, ValueNetwork
from cartpole_course.rl.reinforce import PolicyNetwork
from cartpole_course.rl.sarsa import (SarsaConfig, SarsaPolicy, load_sarsa_policies, save_sarsa_policies)
from cartpole_course.rl.tiles import TileCoder

PARAMS = CartPoleParams.blog()
REGION = [[-0.05, -0.05, -math.pi, -8.0], [0.05, 0.05, math.pi, 8.0]]


# ------------------------------------------------------------------ small real files
def _tree(n=3):
    """A tree of the goal and a branch of n - 1 nodes (no build: the goal's LQR copied)."""
    K, S = goal_lqr(PARAMS, (1.0, 1.0, 10.0, 1.0), 10.0)
    x = np.zeros((n, 4))
    x[1:, 2] = np.linspace(0.3, 0.1, n - 1)
    return LQRTree(params=PARAMS, force_limit=1.0, Q=np.array([1.0, 1.0, 10.0, 1.0]), R=10.0, x=x, u=np.zeros(n),
                   K=np.tile(K, (n, 1)), k=np.zeros(n), S=np.tile(S, (n, 1, 1)), rho=np.full(n, 5.0),
                   next=np.r_[0, np.arange(2, n), 0], ttg=np.r_[0, np.arange(n - 1, 0, -1)], branch=np.r_[-1, np.zeros(n - 1, int)],
                   entry=np.ones(n, dtype=bool))


def _sarsa_policies():
    coder = SarsaConfig().tile_coder()
    w = np.arange(3 * coder.n_features, dtype=float).reshape(3, coder.n_features)
    return [SarsaPolicy(w, coder, "MountainCar-v0"), SarsaPolicy(-w, coder, "MountainCar-v0")]


@pytest.fixture
def files(tmp_path):
    """One real file of each kind, and damaged ones made from them."""
    f = {"tree": _tree().save(tmp_path / "tree.npz")}
    torch.manual_seed(0)
    save_policy(PolicyNetwork(4), tmp_path / "policy.npz")
    f["policy"] = tmp_path / "policy.npz"
    save_policies([PolicyNetwork(4), PolicyNetwork(4)], tmp_path / "policies.npz")
    f["policies"] = tmp_path / "policies.npz"
    net = PolicyNetwork(4)   # a student's file of format 1 (torch.save), which the loaders still read
    f["old_policy"] = tmp_path / "old_policy.pt"
    torch.save({"format": 1, "class": "PolicyNetwork", "spec": net.spec(), "state_dict": net.state_dict()},
               f["old_policy"])
    save_sarsa_policies(tmp_path / "sarsa.npz", _sarsa_policies())
    f["sarsa"] = tmp_path / "sarsa.npz"
    f["text"] = tmp_path / "notes.txt"
    f["text"].write_text("episode,return\n1,-200\n")
    for name in ("tree", "policies", "sarsa"):
        data = f[name].read_bytes()
        f[f"truncated_{name}"] = tmp_path / f"truncated_{f[name].name}"
        f[f"truncated_{name}"].write_bytes(data[: len(data) // 2])
    f["empty"] = tmp_path / "empty.npz"
    f["empty"].write_bytes(b"")
    f["npy"] = tmp_path / "weights.npy"
    np.save(f["npy"], np.zeros(3))
    f["torch_other"] = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, f["torch_other"])
    return f


# ---------------------------------------------------------- what a file looks like
@pytest.mark.parametrize("name, kind", [
    ("tree", "a numpy .npz archive"), ("sarsa", "a numpy .npz archive"), ("old_policy", "a torch file"),
    ("policy", "a numpy .npz archive (arrays: header, policy/weights.0"),
    ("text", "text (starting 'episode,return')"), ("truncated_tree", "a truncated or damaged zip archive"),
    ("truncated_policies", "a truncated or damaged zip archive"), ("empty", "an empty file"),
    ("npy", "a numpy .npy array"),
])
def test_file_kind_tells_the_kinds_apart(files, name, kind):
    assert file_kind(files[name]).startswith(kind)


def test_check_file_kind_names_the_file_the_expectation_and_the_finding(files):
    with pytest.raises(ValueError, match=r"notes\.txt: expected a numpy \.npz archive, but found text"):
        check_file_kind(files["text"], "a numpy .npz archive", ("a numpy .npz archive",))


def test_check_file_kind_of_no_file_is_file_not_found(files):
    with pytest.raises(FileNotFoundError, match="no file at"):
        check_file_kind(files["text"].with_name("nope.npz"), "x", ("x",))


# ------------------------------------------------------------ LQRTree.load
@pytest.mark.parametrize("name, found", [
    ("truncated_tree", "a truncated or damaged zip archive"),
    ("text", "text"),
    ("old_policy", r"a torch file \(torch\.save\)"),
    ("empty", "an empty file"),
    ("npy", r"a numpy \.npy array"),
])
def test_tree_load_refuses_a_damaged_or_foreign_file(files, name, found):
    with pytest.raises(TreeFileError, match=rf"{files[name].name}: expected an LQR-tree file written by "
                                            rf"LQRTree\.save.*but found {found}"):
        LQRTree.load(files[name])


def test_tree_load_refuses_another_npz_naming_the_missing_arrays(files):
    with pytest.raises(TreeFileError, match=r"sarsa\.npz is not an LQR-tree file.*\['K', 'S', 'branch'"):
        LQRTree.load(files["sarsa"])


def _resave(path, out, **changes):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    np.savez(out, **arrays)
    return out


def test_tree_load_refuses_a_rho_shorter_than_the_nodes(files, tmp_path):
    bad = _resave(files["tree"], tmp_path / "short_rho.npz", rho=np.full(2, 5.0))
    with pytest.raises(TreeFileError, match=r"short_rho\.npz: its contents do not fit each other: "
                                            r"LQRTree\.rho must have shape \(3,\) to match x's 3 nodes, got shape \(2,\)"):
        LQRTree.load(bad)


def test_tree_load_refuses_a_successor_that_is_no_node(files, tmp_path):
    bad = _resave(files["tree"], tmp_path / "next.npz", next=np.array([0, 2, 7]))
    with pytest.raises(TreeFileError, match=r"next\.npz.*LQRTree\.next must hold node indices in \[0, 3\); "
                                            r"node 2 has next = 7"):
        LQRTree.load(bad)


def test_tree_load_refuses_a_header_that_is_not_json(files, tmp_path):
    bad = _resave(files["tree"], tmp_path / "header.npz", header=np.array("{not json"))
    with pytest.raises(TreeFileError, match=r"header\.npz is not an LQR-tree file: its header is not JSON"):
        LQRTree.load(bad)


def test_tree_load_of_no_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        LQRTree.load(tmp_path / "nope.npz")


# ------------------------------------------------------------ LQRTree and TreePolicy
@pytest.mark.parametrize("field, value, error, match", [
    ("K", np.zeros((3, 5)), ValueError, r"LQRTree\.K must have shape \(3, 4\) to match x's 3 nodes, got shape \(3, 5\)"),
    ("S", np.zeros((3, 4)), ValueError, r"LQRTree\.S must have shape \(3, 4, 4\).*got shape \(3, 4\)"),
    ("x", np.zeros((3, 3)), ValueError, r"LQRTree\.x must have shape \(N, 4\).*got shape \(3, 3\)"),
    ("rho", np.array([5.0, -1.0, 5.0]), ValueError, r"LQRTree\.rho .* node 1 has rho = -1\.0"),
    ("u", np.array([0.0, np.nan, 0.0]), ValueError, r"LQRTree\.u must be finite"),
    ("entry", np.ones(3), TypeError, r"LQRTree\.entry must be a bool array, got dtype float64"),
    ("next", np.array([1, 2, 0]), ValueError, r"node 0 must be the goal, its own successor"),
    ("force_limit", 0.0, ValueError, r"LQRTree\.force_limit must be a finite number > 0"),
    ("Q", np.ones(3), ValueError, r"LQRTree\.Q must be 4 finite diagonal weights.*got shape \(3,\)"),
    ("params", "blog", TypeError, r"LQRTree\.params must be a CartPoleParams, got str"),
])
def test_tree_refuses_fields_that_do_not_fit(field, value, error, match):
    t = _tree()
    kwargs = {name: getattr(t, name) for name in t.__dataclass_fields__}
    kwargs[field] = value
    with pytest.raises(error, match=match):
        LQRTree(**kwargs)


@pytest.mark.parametrize("tree, tol, error, match", [
    ("tree.npz", 0.1, TypeError, "TreePolicy: tree must be an LQRTree, got str"),
    (None, 0.0, ValueError, "TreePolicy: tol must be a finite number > 0, got 0.0"),
    (None, math.nan, ValueError, "TreePolicy: tol must be a finite number > 0"),
])
def test_tree_policy_refuses_bad_arguments(tree, tol, error, match):
    with pytest.raises(error, match=match):
        TreePolicy(_tree() if tree is None else tree, tol)


# ------------------------------------------------------------ build_tree's ranges
@pytest.mark.parametrize("kwargs, error, match", [
    (dict(deep=1.5), ValueError, r"deep must be in \(0, 1\], got 1\.5"),
    (dict(deep=0.0), ValueError, r"deep must be in \(0, 1\], got 0\.0"),
    (dict(deep=math.nan), ValueError, r"deep must be in \(0, 1\]"),
    (dict(deep="deep"), TypeError, "deep must be a number, got str"),
    (dict(plan_force_fraction=1.2), ValueError, r"plan_force_fraction must be in \(0, 1\], got 1\.2"),
    (dict(plan_force_fraction="all"), TypeError, "plan_force_fraction must be a number, got str"),
    (dict(final_margin=0.0), ValueError, r"final_margin must be in \(0, 1\), got 0\.0"),
    (dict(goal_samples=0), ValueError, "goal_samples must be an integer >= 1, got 0"),
    (dict(k_energy=0.0), ValueError, r"k_energy must be in \(0, inf\), got 0\.0"),
    (dict(rho_init=-1.0), ValueError, r"rho_init must be in \(0, inf\), got -1\.0"),
    (dict(backbone_horizon=0), ValueError, "backbone_horizon must be an integer >= 1"),
    (dict(backbone=[0.0, 0.0, 3.0, 0.0]), ValueError, r"backbone must be .* shape \(b, 4\).*got shape \(4,\)"),
    (dict(progress=True), TypeError, "progress must be None or a callable"),
])
def test_build_tree_refuses_values_outside_their_documented_range(kwargs, error, match):
    with pytest.raises(error, match=match):
        build_tree(PARAMS, 1.0, REGION, 0, **kwargs)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(deep=2.0), ValueError, r"deep must be in \(0, 1\], got 2\.0"),
    (dict(check_every=0), ValueError, "check_every must be an integer >= 1, got 0"),
    (dict(planner="energy"), TypeError, "planner must be None or a batched policy"),
    (dict(states0=np.zeros((2, 3))), ValueError, r"states0 must have shape \(\.\.\., 4\).*got shape \(2, 3\)"),
])
def test_run_tree_refuses_bad_arguments(kwargs, error, match):
    args = dict(states0=np.zeros((2, 4)), horizon=5)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        run_tree(_tree(), **args)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(force_limit="10"), TypeError, "EnergyPlanner: force_limit must be a number, got str"),
    (dict(k_energy=math.inf), ValueError, "EnergyPlanner: k_energy must be finite"),
    (dict(cart_share=1.5), ValueError, r"cart_share must be in \[0, 1\], got 1\.5"),
    (dict(pump=3), TypeError, "EnergyPlanner: pump must be None or a batched policy"),
])
def test_energy_planner_refuses_bad_arguments(kwargs, error, match):
    args = dict(force_limit=1.0)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        EnergyPlanner(PARAMS, **args)


# ------------------------------------------------------------ load_policy / load_policies
@pytest.mark.parametrize("loader", [load_policy, load_policies])
@pytest.mark.parametrize("name, found", [
    ("sarsa", r"a numpy \.npz archive \(arrays: format, env_id, weights"),
    ("text", "text"),
    ("truncated_policies", "a truncated or damaged zip archive"),
    ("tree", r"a numpy \.npz archive"),
    ("npy", r"a numpy \.npy array"),
    ("empty", "an empty file"),
])
def test_policy_loaders_refuse_a_damaged_or_foreign_file(files, loader, name, found):
    with pytest.raises(ValueError, match=rf"policy file .*{files[name].name}: expected a network file "
                                         rf"written by save_policy or save_policies.*but found {found}"):
        loader(files[name])


def test_policy_loader_refuses_a_torch_file_of_another_kind(files):
    with pytest.raises(ValueError, match=r"other\.pt is not a policy file of format 1.*but found a torch file "
                                         r"holding a dict with keys \['weights'\]"):
        load_policy(files["torch_other"])


def test_policy_loader_refuses_weights_that_do_not_fit_the_saved_network(tmp_path):
    entry = {"format": 1, "class": "PolicyNetwork", "spec": PolicyNetwork(4).spec(),
             "state_dict": PolicyNetwork(4, hidden=5).state_dict()}
    torch.save(entry, tmp_path / "mixed.pt")
    with pytest.raises(ValueError, match=r"mixed\.pt: the saved weights do not fit a PolicyNetwork of spec "
                                         r".*size mismatch"):
        load_policy(tmp_path / "mixed.pt")


def test_policy_loader_refuses_a_spec_that_builds_no_network(tmp_path):
    entry = {"format": 1, "class": "PolicyNetwork", "spec": {**PolicyNetwork(4).spec(), "hidden": 0},
             "state_dict": PolicyNetwork(4).state_dict()}
    torch.save(entry, tmp_path / "spec.pt")
    with pytest.raises(ValueError, match=r"spec\.pt: the saved spec .* does not build a PolicyNetwork: "
                                         r"PolicyNetwork: hidden must be an integer >= 1, got 0"):
        load_policy(tmp_path / "spec.pt")


def test_policies_loader_refuses_a_group_that_is_not_a_list(tmp_path):
    torch.save({"format": 1, "groups": {"policies": {"a": 1}}}, tmp_path / "groups.pt")
    with pytest.raises(ValueError, match=r"groups\.pt\[policies\]: expected a list of saved policies, but found a dict"):
        load_policies(tmp_path / "groups.pt")


def test_policies_loader_refuses_an_entry_that_is_not_a_network(tmp_path):
    torch.save({"format": 1, "groups": {"policies": [{"class": "PolicyNetwork"}]}}, tmp_path / "entry.pt")
    with pytest.raises(ValueError, match=r"entry\.pt\[policies\]\[0\]: expected a saved network.*but found \['class'\]"):
        load_policies(tmp_path / "entry.pt")


# -------------------------------------------- the .npz network files (format 2) and the old torch ones
def test_policy_loader_still_reads_an_old_torch_file(files):
    old = torch.load(files["old_policy"], weights_only=True)["state_dict"]
    assert all(torch.equal(t, old[k]) for k, t in load_policy(files["old_policy"]).state_dict().items())


def test_policies_are_saved_only_as_npz(tmp_path):
    with pytest.raises(ValueError, match=r"cannot save networks to .*p\.pt: a network file is a numpy \.npz archive "
                                         r"\(format 2\), so its name must end in \.npz, for example p\.npz"):
        save_policy(PolicyNetwork(4), tmp_path / "p.pt")
    with pytest.raises(ValueError, match=r"its name must end in \.npz"):
        save_policies([PolicyNetwork(4)], tmp_path / "p")
    assert not list(tmp_path.iterdir())


def _header(path):
    import json

    with np.load(path, allow_pickle=False) as data:
        return json.loads(data["header"].item())


def test_policy_loaders_refuse_an_npz_without_a_header(files, tmp_path):
    with np.load(files["policy"]) as data:
        arrays = {k: data[k] for k in data.files if k != "header"}
    np.savez(tmp_path / "headless.npz", **arrays)
    for loader in (load_policy, load_policies):
        with pytest.raises(ValueError, match=r"policy file .*headless\.npz: expected a network file .*but found a "
                                             r"numpy \.npz archive \(arrays: policy/weights\.0.*"
                                             r"with no 'header' entry"):
            loader(tmp_path / "headless.npz")


def test_policy_loaders_refuse_a_damaged_npz(files, tmp_path):
    """A zip whose table of contents is intact (so it looks like an .npz) but whose weights are damaged."""
    import struct
    import zipfile

    data = bytearray(files["policies"].read_bytes())
    with zipfile.ZipFile(files["policies"]) as z:
        info = z.getinfo("policies/0/weights.0.npy")
    name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26: info.header_offset + 30])
    start = info.header_offset + 30 + name_len + extra_len
    for i in range(start + 5, start + 25):
        data[i] ^= 0xFF
    (tmp_path / "damaged.npz").write_bytes(bytes(data))
    assert file_kind(tmp_path / "damaged.npz").startswith("a numpy .npz archive")
    with pytest.raises(ValueError, match=r"policy file .*damaged\.npz: expected a network file .*but found a damaged "
                                         r"numpy \.npz archive \((BadZipFile|error)"):
        load_policies(tmp_path / "damaged.npz")


@pytest.mark.parametrize("header, match", [
    ("not json {", r"its 'header' is not JSON"),
    (None, r"bad\.npz: expected a network file .*but found a numpy \.npz archive .*whose header holds a NoneType"),
    ({"format": 1, "policy": {}}, r"bad\.npz: expected a network file .*whose header is of format 1, not 2"),
    ({"format": 3, "policy": {}}, r"bad\.npz: expected a network file .*whose header is of format 3, not 2"),
    ({"format": 2, "policy": {"class": "PolicyNetwork", "spec": {}}},
     r"expected a saved network, a dict with 'class', 'spec' and 'params', but found \['class', 'spec'\]"),
    ({"format": 2, "nets": []}, r"expected its header to hold 'policy' \(one network\) or 'groups'"),
])
def test_policy_loader_refuses_a_bad_header(files, tmp_path, header, match):
    import json

    bad = _resave(files["policy"], tmp_path / "bad.npz",
                  header=np.array(header if isinstance(header, str) else json.dumps(header)))
    with pytest.raises(ValueError, match=match):
        load_policy(bad)


def test_policy_loader_refuses_a_header_that_is_no_string(files, tmp_path):
    bad = _resave(files["policy"], tmp_path / "bad.npz", header=np.zeros(3))
    with pytest.raises(ValueError, match=r"bad\.npz: its 'header' must be a 0-d string array holding JSON, but found "
                                         r"a float64 array of shape \(3,\)"):
        load_policy(bad)


def test_policy_loader_refuses_a_weight_of_the_wrong_shape(files, tmp_path):
    bad = _resave(files["policy"], tmp_path / "shape.npz", **{"policy/weights.0": np.zeros((12, 5), np.float32)})
    with pytest.raises(ValueError, match=r"shape\.npz: the saved weights do not fit a PolicyNetwork of spec "
                                         r".*size mismatch for weights\.0"):
        load_policy(bad)


def test_policy_loader_refuses_a_weight_of_another_dtype(files, tmp_path):
    bad = _resave(files["policy"], tmp_path / "dtype.npz", **{"policy/weights.0": np.zeros((12, 4))})
    with pytest.raises(ValueError, match=r"dtype\.npz: the saved weight 'weights\.0' is torch\.float64, but a "
                                         r"PolicyNetwork's is torch\.float32"):
        load_policy(bad)


def test_policy_loader_refuses_a_missing_or_an_unlisted_array(files, tmp_path):
    with np.load(files["policy"]) as data:
        arrays = {k: data[k] for k in data.files if k != "policy/biases.1"}
    np.savez(tmp_path / "missing.npz", **arrays)
    with pytest.raises(ValueError, match=r"missing\.npz: its header lists the weight 'biases\.1', but the archive "
                                         r"has no array 'policy/biases\.1'"):
        load_policy(tmp_path / "missing.npz")
    extra = _resave(files["policies"], tmp_path / "extra.npz",
                    **{"policies/2/weights.0": np.zeros((12, 4), np.float32)})
    with pytest.raises(ValueError, match=r"extra\.npz: holds arrays that its header does not list: "
                                         r"\['policies/2/weights\.0'\]"):
        load_policies(extra)


def test_policy_loader_never_unpickles_an_object_array(files, tmp_path):
    bad = _resave(files["policy"], tmp_path / "pickled.npz", **{"policy/weights.0": np.array([{"a": 1}], dtype=object)})
    with pytest.raises(ValueError, match=r"pickled\.npz: expected a network file .*but found a numpy \.npz archive "
                                         r"holding pickled objects"):
        load_policy(bad)


def test_npz_policy_loaders_say_which_loader_or_group(files):
    with pytest.raises(ValueError, match=r"policies\.npz holds several policies; use load_policies"):
        load_policy(files["policies"])
    with pytest.raises(ValueError, match=r"policy\.npz holds one policy; use load_policy"):
        load_policies(files["policy"])
    with pytest.raises(KeyError, match=r"has no group 'limit_500'; it has \['policies'\]"):
        load_policies(files["policies"], "limit_500")
    assert _header(files["policies"])["groups"]["policies"][1]["class"] == "PolicyNetwork"


# ------------------------------------------------------------ load_sarsa_policies
@pytest.mark.parametrize("name, found", [
    ("text", "text"),
    ("old_policy", r"a torch file \(torch\.save\)"),
    ("truncated_sarsa", "a truncated or damaged zip archive"),
    ("empty", "an empty file"),
    ("npy", r"a numpy \.npy array"),
])
def test_sarsa_loader_refuses_a_damaged_or_foreign_file(files, name, found):
    with pytest.raises(ValueError, match=rf"SARSA policy file .*{files[name].name}: expected a numpy \.npz archive "
                                         rf"written by .*save_sarsa_policies, but found {found}"):
        load_sarsa_policies(files[name])


def test_sarsa_loader_refuses_another_npz(files):
    with pytest.raises(ValueError, match=r"tree\.npz is not a SARSA policy file .*found the arrays \['K', 'S'"):
        load_sarsa_policies(files["tree"])


def test_sarsa_loader_refuses_weights_narrower_than_the_coder(files, tmp_path):
    with np.load(files["sarsa"]) as data:
        weights = data["weights"][..., :-1]
    bad = _resave(files["sarsa"], tmp_path / "narrow.npz", weights=weights)
    with pytest.raises(ValueError, match=r"narrow\.npz: its arrays do not fit each other: SarsaPolicy: weights must "
                                         r"have shape \(n_actions, n_features\) = \(n_actions, 648\).*got shape \(3, 647\)"):
        load_sarsa_policies(bad)


def test_sarsa_loader_names_missing_arrays(files, tmp_path):
    with np.load(files["sarsa"]) as data:
        arrays = {k: data[k] for k in data.files if k != "offsets"}
    np.savez(tmp_path / "partial.npz", **arrays)
    with pytest.raises(ValueError, match=r"partial\.npz: expected the arrays of save_sarsa_policies, but \['offsets'\] "
                                         r"are missing"):
        load_sarsa_policies(tmp_path / "partial.npz")


# ------------------------------------------------------------ SarsaPolicy and SarsaConfig
@pytest.mark.parametrize("weights, coder, env_id, error, match", [
    (np.zeros((3, 100)), None, "MountainCar-v0", ValueError,
     r"SarsaPolicy: weights must have shape \(n_actions, n_features\) = \(n_actions, 648\).*got shape \(3, 100\)"),
    (np.zeros(648), None, "MountainCar-v0", ValueError, r"SarsaPolicy: weights must have shape .*got shape \(648,\)"),
    (np.zeros((3, 648)), None, "Acrobot-v1", ValueError, "SarsaPolicy: the coder tiles 2 features, but Acrobot-v1 gives 4"),
    (np.zeros((3, 648)), None, "Pendulum-v1", ValueError, "SarsaPolicy: unknown env_id 'Pendulum-v1'; SARSA knows"),
    (np.zeros((3, 648)), "coder", "MountainCar-v0", TypeError, "SarsaPolicy: coder must be a TileCoder, got str"),
    ("weights", None, "MountainCar-v0", TypeError, "SarsaPolicy: weights must be an array of numbers, got str"),
])
def test_sarsa_policy_refuses_arrays_that_do_not_fit(weights, coder, env_id, error, match):
    coder = SarsaConfig().tile_coder() if coder is None else coder
    with pytest.raises(error, match=match):
        SarsaPolicy(weights, coder, env_id)


def test_sarsa_config_refuses_a_box_of_another_dimension():
    with pytest.raises(ValueError, match=r"SarsaConfig\.low and \.high must have one value per feature of "
                                         r"MountainCar-v0 \(2\), got 3"):
        SarsaConfig(low=(-1.2, -0.07, 0.0), high=(0.6, 0.07, 1.0))


def test_sarsa_policy_accepts_a_good_coder():
    coder = TileCoder((-1.2, -0.07), (0.6, 0.07), 4, 4)
    p = SarsaPolicy(np.zeros((3, coder.n_features)), coder, "MountainCar-v0")
    assert p.act(np.zeros((2, 2), dtype=np.float32)).tolist() == [0, 0]


# ------------------------------------------------------------ networks
@pytest.mark.parametrize("make, error, match", [
    (lambda: PolicyNetwork(0), ValueError, "PolicyNetwork: obs_dim must be an integer >= 1, got 0"),
    (lambda: PolicyNetwork(4, hidden=-1), ValueError, "PolicyNetwork: hidden must be an integer >= 1, got -1"),
    (lambda: PolicyNetwork(4.5), TypeError, r"PolicyNetwork: obs_dim must be an integer >= 1, got 4\.5"),
    (lambda: MLPPolicy(5, n_actions=0), ValueError, "MLPPolicy: n_actions must be an integer >= 1, got 0"),
    (lambda: MLPPolicy(5, hidden=(32, 0)), ValueError, r"MLPPolicy: hidden\[1\] must be an integer >= 1, got 0"),
    (lambda: ValueNetwork(5, hidden=32), TypeError, "ValueNetwork: hidden must be a sequence of layer sizes, got 32"),
])
def test_networks_refuse_sizes_that_build_no_layer(make, error, match):
    with pytest.raises(error, match=match):
        make()


def _stacked_policy_of_a_string():
    from cartpole_course.rl.batched import StackedPolicy

    return StackedPolicy([PolicyNetwork(4), "net"])


def _stacked_mlp_of_an_int():
    from cartpole_course.rl.stacked import StackedMLP

    return StackedMLP([3])


def _masked_adam(lr=0.01, betas=(0.9, 0.999)):
    from cartpole_course.rl.stacked import MaskedAdam

    return MaskedAdam([torch.zeros(2, 3)], lr, betas=betas)


def _streams_of_an_int():
    from cartpole_course.rl.vecenv import UniformStreams

    return UniformStreams([0])


def _lanes_of_a_dict():
    from cartpole_course.rl.lanes import CartPoleLanes

    return CartPoleLanes([0], task={"reward": "default"})


def _gym_envs_of_no_seeds():
    from cartpole_course.rl.stacked import GymEnvs

    return GymEnvs("CartPole-v1", [])


def _config(module, cls, **fields):
    import importlib

    return getattr(importlib.import_module(f"cartpole_course.rl.{module}"), cls)(**fields)


@pytest.mark.parametrize("make, error, match", [
    (_stacked_policy_of_a_string, TypeError, r"StackedPolicy: policies\[1\] must be a PolicyNetwork, got str"),
    (_stacked_mlp_of_an_int, TypeError, r"StackedMLP: networks\[0\] must be an MLPPolicy or a ValueNetwork, got int"),
    (lambda: _masked_adam(lr=0), ValueError, "MaskedAdam: lr must be a finite number > 0, got 0"),
    (lambda: _masked_adam(betas=(0.9, 1.0)), ValueError, r"MaskedAdam: betas must be two numbers in \[0, 1\)"),
    (_streams_of_an_int, TypeError, r"generators\[0\] must be a numpy\.random\.Generator, got int"),
    (_lanes_of_a_dict, TypeError, "task must be a CartPoleTask or None, got dict"),
    (_gym_envs_of_no_seeds, ValueError, "GymEnvs needs at least one seed, got 0"),
    (lambda: _config("reinforce", "ReinforceConfig", eval_max_steps=0), ValueError,
     "ReinforceConfig.eval_max_steps must be None or an integer >= 1, got 0"),
    (lambda: _config("reinforce", "ReinforceConfig", params="blog"), TypeError,
     "params must be a CartPoleParams, got str"),
    (lambda: _config("random_search", "RandomSearchConfig", task={"q": 5.0}), TypeError,
     "RandomSearchConfig.task must be a QuadraticTask, got dict"),
    (lambda: _config("linear_reinforce", "LinearReinforceConfig", task={"q": 5.0}), TypeError,
     "LinearReinforceConfig.task must be a QuadraticTask, got dict"),
])
def test_rl_constructors_refuse_what_is_not_theirs(make, error, match):
    with pytest.raises(error, match=match):
        make()


# ------------------------------------------------------------ compare
def _trial(**changes):
    from cartpole_course.compare.arena import Trial

    good = dict(name="t", starts=np.zeros((2, 4)), steps=60, x_limit=2.4, theta_limit=math.inf, rule="hold",
                seed=0, keys=np.arange(2), tol=0.1)
    return Trial(**{**good, **changes})


def _search_policy(gains, **kwargs):
    from cartpole_course.compare.contestants import SearchPolicy

    return SearchPolicy(PARAMS, gains, **kwargs)


def _quadratic_task_of_a_string():
    from cartpole_course.compare.linear import QuadraticTask

    return QuadraticTask(params="gym")


def _stateful_force_policy_without_reset():
    from cartpole_course.compare.protocol import ForcePolicy

    return ForcePolicy(lambda s, active: s[..., 0], stateful=True)


@pytest.mark.parametrize("make, error, match", [
    (_quadratic_task_of_a_string, TypeError, "QuadraticTask.params must be a CartPoleParams, got str"),
    (_stateful_force_policy_without_reset, TypeError, "a stateful fn must have a reset"),
    (lambda: _search_policy(np.zeros((12, 4))), ValueError,
     r"Incompatible dimensions of gains: expected \(12, 5\) but found \(12, 4\)"),
    (lambda: _search_policy(np.zeros((12, 5)), depth=0), ValueError, "depth must be an integer >= 1, got 0"),
    (lambda: _search_policy(np.zeros((12, 5)), force_limit=-1.0), ValueError,
     "force_limit must be a finite number > 0, got -1.0"),
    (lambda: _trial(theta_limit=0.0), ValueError, r"theta_limit must be a number > 0 \(inf: no limit\), got 0\.0"),
    (lambda: _trial(hold_steps=2.5), ValueError, r"hold_steps must be an integer in \[0, steps\] = \[0, 60\], got 2\.5"),
    (lambda: _trial(starts=np.full((2, 4), np.nan)), ValueError, "starts must be finite"),
])
def test_compare_constructors_refuse_bad_arguments(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_nearest_point_policy_refuses_points_of_another_width():
    from cartpole_course.lqr_trees_variant import NearestPointPolicy

    with pytest.raises(ValueError, match=r"points must be finite with shape \(M, 2\).*got shape \(3, 4\)"):
        NearestPointPolicy(np.zeros((3, 4)), np.zeros((3, 4)))


@pytest.mark.parametrize("name, content, found", [
    ("data.bin", b"\xff\xfe\x00\x01" * 8, "binary data"),
    ("notes.py", b"Results: see the table (below\n", "text that is not Python"),
])
def test_lines_of_code_refuses_a_file_that_is_not_python(tmp_path, name, content, found):
    from cartpole_course.compare.cost import lines_of_code

    (tmp_path / name).write_bytes(content)
    with pytest.raises(ValueError, match=rf"{name}: expected a Python source file, but found {found}"):
        lines_of_code(tmp_path / name)


# ------------------------------------------------------------ exectimes
def test_chapter_times_refuses_a_damaged_environment_pickle(tmp_path):
    from cartpole_course.exectimes import _from_environment

    (tmp_path / ".doctrees").mkdir()
    (tmp_path / ".doctrees" / "environment.pickle").write_bytes(b"\x80\x04\x95")
    with pytest.raises(ValueError, match=r"environment\.pickle: expected Sphinx's pickled build environment, but "
                                         r"found a damaged or foreign pickle"):
        _from_environment(tmp_path)
