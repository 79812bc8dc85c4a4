"""Issue 13 item 2: a run that never comes near the wall is bitwise unchanged by the contact
model. The quickstart (D_bar = 0.342) with wall.contact / rod.self_contact true (the defaults)
and false, through the YAML: identical samples in every field that existed before contact
(GOLDEN_FIELDS), the contact observables NULL with the model off and a gap above d_hat with it
on; the run_key of the default file is the one without the new keys, that of the off file not.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from helix_cli.config.resolve import resolve_text
from helix_cli.driver import simulate
from helix_cli.protocols.build import build_experiment
from helix_cli.simulation import MemorySink
from test_config_compat import GOLDEN_FIELDS

ROOT = Path(__file__).resolve().parents[1]


def _plan(contact: bool | None):
    data = yaml.safe_load((ROOT / "experiments" / "quickstart.yaml").read_text())
    if contact is not None:
        data["wall"]["contact"] = contact
        data["rod"]["self_contact"] = contact
    return build_experiment(resolve_text(yaml.safe_dump(data)))[0]


def test_quickstart_contact_on_and_off_give_bitwise_identical_samples():
    default, on, off = _plan(None), _plan(True), _plan(False)
    assert default.run_key == on.run_key, "writing the defaults must not change the run_key"
    assert off.run_key != on.run_key, "contact off is other physics: its own run_key"
    assert on.spec.numerics.wall_contact and on.spec.numerics.self_contact
    assert not off.spec.numerics.wall_contact and not off.spec.numerics.self_contact
    samples = {}
    for name, plan in (("on", on), ("off", off)):
        spec = dataclasses.replace(plan.spec, duration=plan.spec.duration / 8)
        sink = MemorySink()
        simulate(spec, sink)
        samples[name] = sink.samples
    a = np.array([[getattr(s, c) for c in GOLDEN_FIELDS] for s in samples["on"]], dtype=float)
    b = np.array([[getattr(s, c) for c in GOLDEN_FIELDS] for s in samples["off"]], dtype=float)
    assert a.shape == b.shape and a.shape[0] > 10
    diff = np.argwhere(a != b)
    assert a.tobytes() == b.tobytes(), (
        f"contact on vs off: {len(diff)} sample values differ, first at sample {diff[0][0]} "
        f"field {GOLDEN_FIELDS[diff[0][1]]}: {a[tuple(diff[0])]!r} vs {b[tuple(diff[0])]!r}")
    r0 = on.spec.rod.cross_section_radius
    d_hat = on.spec.numerics.contact_distance_ratio * r0
    for s in samples["off"]:
        assert (s.wall_gap, s.contact_force, s.self_gap, s.self_contact_force) == (None,) * 4
    gaps = [s.wall_gap for s in samples["on"]]
    assert min(gaps) > d_hat, f"quickstart came within d_hat: min gap {min(gaps) / r0:.3f} r0"
    assert all(s.contact_force == 0.0 and s.self_contact_force == 0.0 for s in samples["on"])
    print(f"{a.shape[0]} samples identical; min wall_gap {min(gaps) / r0:.2f} r0")


def test_contact_settings_are_validated_and_reach_the_numerics():
    import pytest

    from helix_cli.config.errors import ConfigError
    data = yaml.safe_load((ROOT / "experiments" / "quickstart.yaml").read_text())
    data["numerics"]["contact_rest_gap_ratio"] = 0.6          # above d_hat / r0 = 0.5
    with pytest.raises(ConfigError) as info:
        resolve_text(yaml.safe_dump(data))
    msg = str(info.value)
    assert "contact_rest_gap_ratio" in msg and "0.6" in msg, msg
    data["numerics"]["contact_rest_gap_ratio"] = 0.2
    data["numerics"]["contact_distance_ratio"] = 0.8
    data["wall"]["contact"] = "yes"                            # strict boolean
    with pytest.raises(ConfigError) as info:
        resolve_text(yaml.safe_dump(data))
    assert "contact" in str(info.value), str(info.value)
    data["wall"]["contact"] = False
    n = resolve_text(yaml.safe_dump(data)).points[0].numerics
    assert (n.wall_contact, n.self_contact, n.contact_distance_ratio,
            n.contact_rest_gap_ratio) == (False, True, 0.8, 0.2)


def test_wall_friction_setting_keeps_run_keys_and_reaches_the_loads():
    """wall.friction (default 0): writing 0 keeps the run_key and builds no friction; mu_f > 0
    is other physics (its own run_key) and builds a WallFriction with eps_v from
    numerics.friction_velocity_ratio; friction without wall contact, or negative, is an error
    naming the field."""
    import pytest

    from helix_cli import driver
    from helix_cli.config.errors import ConfigError
    from helix_cli.physics.contact.friction import WallFriction

    def plan(wall=None, numerics=None):
        data = yaml.safe_load((ROOT / "experiments" / "quickstart.yaml").read_text())
        data["wall"].update(wall or {})
        data["numerics"].update(numerics or {})
        return build_experiment(resolve_text(yaml.safe_dump(data)))[0]

    default = plan()
    zero = plan({"friction": 0.0}, {"friction_velocity_ratio": 0.05})
    assert zero.run_key == default.run_key, "friction 0 (any mollifier) must keep the run_key"
    on = plan({"friction": 0.3})
    assert on.run_key != default.run_key, "wall.friction 0.3 is other physics: its own run_key"
    slow = plan({"friction": 0.3}, {"friction_velocity_ratio": 0.05})
    assert slow.run_key != on.run_key, "the mollifier speed enters the run_key with friction"
    rod = driver.build_rod(on.spec)
    assert driver.build_loads(default.spec, rod).wall_friction is None
    fr = driver.build_loads(slow.spec, rod).wall_friction
    assert isinstance(fr, WallFriction) and fr.mu_f == 0.3
    v_ref = driver.contact_reference_load(slow.spec) / (4 * np.pi * slow.spec.fluid.viscosity)
    assert fr.eps_v == pytest.approx(0.05 * v_ref, rel=1e-12), f"eps_v {fr.eps_v} vs {0.05 * v_ref}"
    for wall, field in (({"friction": 0.3, "contact": False}, "friction"),
                        ({"friction": -0.1}, "friction")):
        with pytest.raises(ConfigError) as info:
            plan(wall)
        assert f"wall.{field}" in str(info.value) or field in str(info.value), str(info.value)
