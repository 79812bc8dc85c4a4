"""Nothing a user has changes (issue 10, item 7): every experiment file resolves to the
run_keys it had before the typed-run refactor (so existing databases still resume), and the
quick-start and coupling-comparison runs give bitwise-identical samples on the same kind of
BLAS kernels.

tests/data/run_keys.json and tests/data/golden_samples.json were written by the code at commit
f00332d (the last version with dict-valued resolved parameters); the digests by
tests/data/golden_digests.py run there, once per kind of machine (OpenBLAS SkylakeX: an Intel
Xeon, sessions 1-8; Haswell: an AMD EPYC, session 9).
"""

from __future__ import annotations

import dataclasses
import glob
import json
from pathlib import Path

import pytest

from helix_cli.config.resolve import resolve_file
from helix_cli.driver import simulate
from helix_cli.protocols.build import build_experiment
from helix_cli.simulation import MemorySink

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).with_name("data")


def test_every_experiment_file_keeps_its_run_keys(monkeypatch):
    monkeypatch.chdir(ROOT)
    want = json.loads((DATA / "run_keys.json").read_text())
    have = {f: [p.run_key for p in build_experiment(resolve_file(f))]
            for f in sorted(glob.glob("experiments/**/*.yaml", recursive=True))}
    missing = sorted(set(want) - set(have))
    assert not missing, f"experiment files in the table but gone from experiments/: {missing}"
    for f, keys in want.items():
        assert have[f] == keys, (f"{f}: run_keys changed ({len(keys)} before, {len(have[f])} "
                                 f"now; first differing: {next((a[:12], b[:12]) for a, b in zip(keys, have[f]) if a != b) if len(keys) == len(have[f]) else 'count'})")


def _golden_module():
    """tests/data/golden_digests.py (the script that writes the digests; not a package)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("golden_digests", DATA / "golden_digests.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GOLDEN_SCRIPT = _golden_module()
GOLDEN_FIELDS = GOLDEN_SCRIPT.FIELDS     # the Sample fields when the digests were taken
golden_digest = GOLDEN_SCRIPT.digest      # SHA-256 of those fields, one row per sample
# {BLAS signature: {case: digest}}: the bits of a run depend on the BLAS kernels (OpenBLAS's
# SkylakeX and Haswell cores round differently), so each kind of machine has its digests,
# each written by the code of f00332d on such a machine (tests/data/golden_digests.py)
GOLDEN_BY_BLAS = json.loads((DATA / "golden_samples.json").read_text())
BLAS = GOLDEN_SCRIPT.blas_signature()
GOLDEN = GOLDEN_BY_BLAS.get(BLAS)
CASES = sorted(next(iter(GOLDEN_BY_BLAS.values())))


def test_every_blas_kind_has_digests_of_the_same_cases():
    for blas, cases in GOLDEN_BY_BLAS.items():
        assert sorted(cases) == CASES, f"{blas}: cases {sorted(cases)} vs {CASES}"


@pytest.mark.parametrize("case", CASES)
def test_samples_are_bitwise_those_of_the_previous_version(case, monkeypatch):
    if GOLDEN is None:
        pytest.skip(f"no golden digests for this machine's BLAS kernels ({BLAS}; stored: "
                    f"{sorted(GOLDEN_BY_BLAS)}): tests/data/golden_digests.py writes them")
    monkeypatch.chdir(ROOT)
    which, key = case.split(":")[:2]
    path = {"quickstart": "experiments/quickstart.yaml",
            "coupling": "experiments/coupling-comparison.yaml"}[which]
    plan = next(p for p in build_experiment(resolve_file(path)) if p.run_key == key)
    spec = plan.spec
    if which == "coupling":
        spec = dataclasses.replace(spec, duration=float(case.split(":")[2]))
    sink = MemorySink()
    simulate(spec, sink)
    got = golden_digest(sink.samples)
    assert got == GOLDEN[case], (f"{case}: samples differ from the previous version on "
                                 f"{BLAS} (digest {got[:16]} vs {GOLDEN[case][:16]}); last "
                                 f"h_bar {sink.samples[-1].h_bar!r}")


def test_the_lsbt_image_floor_enters_the_run_key_only_with_a_wall():
    """numerics.lsbt_image_floor changes nothing without a wall, so a no-wall point keeps the
    run_key of the file without it (its reference runs are shared); with a wall it is other
    physics and gets its own key."""
    from helix_cli.config.resolve import resolve_text
    text = (ROOT / "experiments" / "quickstart.yaml").read_text()
    floored = text.replace("numerics: {", "numerics: {lsbt_image_floor: 2.0, ")
    assert floored != text, "quickstart.yaml has no inline numerics mapping to extend"
    for wall, same in ((True, False), (False, True)):
        def no_wall(t):
            return t if wall else t + "sweep:\n  wall.distance_ratio: [null]\n"
        plain = build_experiment(resolve_text(no_wall(text)))[0]
        floor = build_experiment(resolve_text(no_wall(floored)))[0]
        assert (plain.run_key == floor.run_key) is same, (
            f"wall {'present' if wall else 'null'}: run_keys {plain.run_key[:12]} vs "
            f"{floor.run_key[:12]}, want {'equal' if same else 'different'}")


def test_richardson_levels_keep_every_run_key_of_the_constant_experiments(monkeypatch):
    """numerics.richardson added to an experiment file: its runs are the file's runs
    (same run_keys, same order) plus two finer runs per point."""
    from helix_cli.config.loader import load_file
    from helix_cli.config.resolve import resolve_data
    monkeypatch.chdir(ROOT)
    want = json.loads((DATA / "run_keys.json").read_text())
    checked = 0
    for f, keys in want.items():
        data, lines = load_file(f)
        if (data.get("protocol") or {}).get("kind") != "constant" or any(
                k.startswith("protocol.kind") for k in (data.get("sweep") or {})):
            continue
        data = dict(data, numerics={**(data.get("numerics") or {}), "richardson": True})
        plans = build_experiment(resolve_data(data, lines, f))
        level0 = [p.run_key for p in plans if p.run.level == 0]
        assert level0 == keys, f"{f}: level-0 run_keys differ from the file's"
        fine = [p for p in plans if p.run.level > 0]
        assert len(fine) == 2 * len(level0) and not {p.run_key for p in fine} & set(keys), f
        checked += 1
    assert checked >= 2, f"only {checked} constant-protocol experiment files checked"
