"""``python -m cartpole_course.studies NAME --migrate-networks``: a stored study's torch networks as ``.npz``.

Studies stored before :mod:`cartpole_course.rl.io` wrote format 2 keep their
networks as format-1 torch files (``policies.pt``, ``networks.pt``).
:func:`migrate_networks` rewrites each as the ``.npz`` of the same stem with
:func:`cartpole_course.rl.io.convert_torch_file`, which checks that every
tensor survives bit for bit; then it deletes the ``.pt`` files and seals the
study again (:func:`cartpole_course.studies._study.seal`), recording the
migration in ``summary.json`` under ``integrity.migrated`` as ``--seal``
records ``integrity.sealed_later``. Nothing else in ``summary.json`` changes
(its own digest stays the same), and the weights are the same numbers, so the
study's ``verify`` still holds.

A study is migrated only if its files match their digests first, so that the
new seal never covers a hand-edited file.
"""

from __future__ import annotations

import datetime as _dt
import json

from ._study import load_results, package_commit, seal

__all__ = ["migrate_networks"]


def migrate_networks(name: str, root=None) -> dict:
    """Convert the ``.pt`` networks of the stored study ``name`` to ``.npz`` and seal it again; the new summary.

    Raises ``ValueError`` if the study holds no ``.pt`` file (nothing to
    migrate), if its files do not match their digests, or if an ``.npz`` of the
    same stem exists already; ``RuntimeError`` (from the conversion) if a tensor
    does not survive bit-exactly. A refusal or a failed conversion leaves the study as it was (the
    ``.pt`` files are deleted only once every ``.npz`` is checked).
    """
    from ..rl.io import convert_torch_file

    stored = load_results(name, root)
    folder = stored.path
    old = sorted(p for p in folder.glob("*.pt") if p.is_file())
    if not old:
        have = sorted(p.name for p in folder.iterdir() if p.is_file())
        raise ValueError(f"{name}: nothing to migrate: {folder} holds no .pt network file (it has {have})")
    problems = stored.integrity_problems()
    if problems:
        raise ValueError(f"{name}: its stored files do not match their digests, so they are not migrated (the new "
                         f"seal would cover them): " + "; ".join(problems))
    clash = [p.with_suffix(".npz").name for p in old if p.with_suffix(".npz").exists()]
    if clash:
        raise ValueError(f"{name}: {', '.join(clash)} exist(s) already next to the .pt file(s); nothing was changed")
    made = []
    try:
        for pt in old:
            made.append(pt.with_suffix(".npz"))
            convert_torch_file(pt, pt.with_suffix(".npz"))   # checks every tensor, bit for bit
    except BaseException:
        for p in made:
            p.unlink(missing_ok=True)
        raise
    for pt in old:
        pt.unlink()
    before = {k: v for k, v in stored.summary["integrity"].items() if k not in ("files", "summary")}
    summary = seal(stored.summary, folder)
    summary["integrity"].update(before)   # keep the record of an earlier --seal (sealed_later)
    summary["integrity"]["migrated"] = {
        "command": f"python -m cartpole_course.studies {name} --migrate-networks",
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "commit": package_commit()["commit"],
        "files": {pt.name: pt.with_suffix(".npz").name for pt in old},
        "bit_exact": True}
    (folder / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    return summary
