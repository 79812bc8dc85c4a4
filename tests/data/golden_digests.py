"""Write the golden sample digests of tests/test_config_compat.py for THIS machine's BLAS
kernels, with the code of the commit this runs in (f00332d for the stored ones):

    git worktree add --detach /tmp/golden f00332d
    cd /tmp/golden && OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD \
        python /path/to/helix/tests/data/golden_digests.py

prints {"<blas>": {case: digest}} for tests/data/golden_samples.json, <blas> the OpenBLAS core
type(s) threadpoolctl reports (the bits of a run depend on them: SkylakeX and Haswell kernels
round differently). Cases: each plan of experiments/quickstart.yaml run to its duration; each
plan of experiments/coupling-comparison.yaml to 4.0 s (implicit) or 0.4 s (explicit)."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np
import scipy.linalg  # noqa: F401 - its OpenBLAS is part of the signature
from threadpoolctl import threadpool_info

FIELDS = ("step", "t", "omega", "h", "h_bar", "f_p", "torque", "stretch_strain",
          "bend_strain", "twist_strain", "inversion_error", "f_r")


def blas_signature() -> str:
    """The BLAS libraries loaded and their core types, e.g. 'openblas:Haswell'."""
    found = sorted({f"{i.get('internal_api')}:{i.get('architecture')}"
                    for i in threadpool_info() if i.get("user_api") == "blas"})
    return "+".join(found)


def digest(samples) -> str:
    arr = np.array([[float(getattr(s, c)) for c in FIELDS] for s in samples])
    return hashlib.sha256(arr.tobytes()).hexdigest()


def main() -> None:
    from helix_cli import driver
    from helix_cli.config.resolve import resolve_file
    from helix_cli.protocols.build import build_experiment
    from helix_cli.simulation import MemorySink

    # helix_cli.driver.simulate now; driver.run_simulation at f00332d
    simulate = getattr(driver, "simulate", None) or driver.run_simulation
    out = {}
    for plan in build_experiment(resolve_file("experiments/quickstart.yaml")):
        sink = MemorySink()
        simulate(plan.spec, sink)
        out[f"quickstart:{plan.run_key}"] = digest(sink.samples)
    for plan in build_experiment(resolve_file("experiments/coupling-comparison.yaml")):
        spec = plan.spec
        implicit = getattr(spec.numerics, "coupling", None) == "implicit"
        duration = 4.0 if implicit else 0.4
        sink = MemorySink()
        simulate(dataclasses.replace(spec, duration=duration), sink)
        out[f"coupling:{plan.run_key}:{duration}"] = digest(sink.samples)
    print(json.dumps({blas_signature(): out}, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
