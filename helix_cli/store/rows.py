"""The rows workers build and the store writes, as plain dicts of column values (no
database code here: a pool or Dask worker builds its rows with numpy alone and never imports
SQLAlchemy, ~0.4 s of its start-up, session 9). helix_cli.store.repository writes them."""

from __future__ import annotations

import io
import math

import numpy as np

from helix_cli.scales import Scales
from helix_cli.simulation import Sample, Snapshot


SAMPLE_COLUMNS = ("step", "t", "t_bar", "omega", "omega_bar", "h", "h_bar", "f_p", "f_p_bar",
                  "torque", "torque_bar", "stretch_strain", "bend_strain", "twist_strain",
                  "inversion_error", "f_r", "f_r_bar", "wall_gap", "contact_force", "self_gap",
                  "self_contact_force")
SNAPSHOT_ARRAYS = ("positions", "theta", "fluid_force", "stretch_strain", "bend_strain",
                   "twist_strain", "contact_force")


def npy_bytes(a: np.ndarray | None) -> bytes | None:
    if a is None:
        return None
    buf = io.BytesIO()
    np.save(buf, np.asarray(a), allow_pickle=False)
    return buf.getvalue()


def npy_load(b: bytes | None) -> np.ndarray | None:
    if b is None:
        return None
    return np.load(io.BytesIO(b), allow_pickle=False)


def _f(x) -> float | None:
    """A float column value: None (SQL NULL) for None and for NaN (e.g. E of RFT runs)."""
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else x


def sample_row(s: Sample, scales: Scales) -> dict:
    """A samples-table row (without run_id) from a Sample; *_bar through Scales."""
    return {"step": int(s.step), "t": float(s.t), "t_bar": scales.t_bar(float(s.t)),
            "omega": float(s.omega), "omega_bar": scales.omega_bar(float(s.omega)),
            "h": _f(s.h), "h_bar": _f(s.h_bar), "f_p": _f(s.f_p),
            "f_p_bar": None if s.f_p is None else scales.force_bar(float(s.f_p)),
            "torque": _f(s.torque),
            "torque_bar": None if s.torque is None else scales.torque_bar(float(s.torque)),
            "stretch_strain": _f(s.stretch_strain), "bend_strain": _f(s.bend_strain),
            "twist_strain": _f(s.twist_strain), "inversion_error": _f(s.inversion_error),
            "f_r": _f(s.f_r), "f_r_bar": None if s.f_r is None else
            scales.force_bar(float(s.f_r)),
            "wall_gap": _f(getattr(s, "wall_gap", None)),
            "contact_force": _f(getattr(s, "contact_force", None)),
            "self_gap": _f(getattr(s, "self_gap", None)),
            "self_contact_force": _f(getattr(s, "self_contact_force", None))}


def snapshot_row(s: Snapshot, scales: Scales) -> dict:
    pos = np.asarray(s.positions, dtype=float)
    return {"step": int(s.step), "t": float(s.t), "t_bar": scales.t_bar(float(s.t)),
            "n_nodes": int(pos.shape[0]), "positions": npy_bytes(pos),
            "theta": npy_bytes(np.asarray(s.theta, dtype=float)),
            "fluid_force": npy_bytes(np.asarray(s.fluid_force, dtype=float)),
            "stretch_strain": npy_bytes(s.stretch_strain), "bend_strain": npy_bytes(s.bend_strain),
            "twist_strain": npy_bytes(s.twist_strain),
            "contact_force": npy_bytes(None if getattr(s, "contact_force", None) is None
                                       else np.asarray(s.contact_force, dtype=float))}


STABILITY_COLUMNS = ("omega", "omega_bar", "sigma", "sigma_bar", "mu1_abs", "mu1_arg", "mu2_abs",
                     "mu2_arg", "mu3_abs", "mu3_arg", "multipliers", "span", "products",
                     "evaluations", "transient_periods", "orbit_residual", "orbit_converged",
                     "n_nodes", "wall_seconds", "mode", "computed_in_run_id")


def mode_positions(mode: np.ndarray) -> np.ndarray | None:
    """The position part of a Floquet mode in the period map's state z (helix_cli.stability.
    periodmap: z = [x_free / l, theta_free, rates]) as a complex (N, 3) array (x / l; the
    clamped nodes 0 and 1 zero), scaled to max |node| = 1 with that node's largest component
    real and positive. None when the length is not that of a clamped DER rod (2 (4N - 8))."""
    from helix_cli.physics.rod.assembly import node_dofs, theta_dofs
    z = np.asarray(mode, dtype=complex).ravel()
    n_free = z.size // 2
    if z.size % 2 or (n_free + 8) % 4:
        return None
    n = (n_free + 8) // 4
    nd, td = node_dofs(n), theta_dofs(n)
    held = set(nd[0].tolist()) | set(nd[1].tolist()) | {int(td[0])}
    free = np.array([d for d in range(4 * n - 1) if d not in held])
    if free.size != n_free:
        return None
    where = {int(d): k for k, d in enumerate(free)}
    pos = np.zeros((n, 3), dtype=complex)
    for i in range(2, n):
        for j in range(3):
            pos[i, j] = z[where[int(nd[i, j])]]
    size = np.linalg.norm(pos, axis=1)
    if not np.any(size > 0):
        return pos
    i = int(np.argmax(size))
    big = pos[i, int(np.argmax(np.abs(pos[i])))]
    return pos * (np.conj(big) / abs(big)) / size[i]


def stability_row(point, scales: Scales, wall_seconds: float | None = None,
                  n_nodes: int | None = None) -> dict:
    """A stability_results row (without run_id) from an evaluated omega: a
    helix_cli.stability StabilityPoint (.omega [rad/s], .growth_rate [1/s], .multipliers
    (.values complex by modulus, .products, .span [s], .modes), .orbit (.residual,
    .converged), .evaluations dict, .transient_periods)."""
    mult, orbit = point.multipliers, point.orbit
    mu = np.asarray(mult.values, dtype=complex)
    sigma = float(point.growth_rate)
    row = {"omega": float(point.omega), "omega_bar": scales.omega_bar(float(point.omega)),
           "sigma": sigma, "sigma_bar": sigma * scales.time,
           "multipliers": [[float(m.real), float(m.imag)] for m in mu],
           "span": _f(getattr(mult, "span", None)),
           "products": None if getattr(mult, "products", None) is None else int(mult.products),
           "evaluations": int(sum((getattr(point, "evaluations", None) or {}).values())),
           "transient_periods": getattr(point, "transient_periods", None),
           "orbit_residual": _f(getattr(orbit, "residual", None)),
           "orbit_converged": None if getattr(orbit, "converged", None) is None
           else bool(orbit.converged),
           "n_nodes": n_nodes, "wall_seconds": _f(wall_seconds), "mode": None,
           "computed_in_run_id": None}
    for k in range(3):
        has = k < mu.size
        row[f"mu{k + 1}_abs"] = float(abs(mu[k])) if has else None
        row[f"mu{k + 1}_arg"] = float(np.angle(mu[k])) if has else None
    modes = getattr(mult, "modes", None)
    if modes is not None and np.size(modes):
        pos = mode_positions(np.asarray(modes)[:, 0])
        row["mode"] = npy_bytes(pos)
        if pos is not None and row["n_nodes"] is None:
            row["n_nodes"] = int(pos.shape[0])
    return row
