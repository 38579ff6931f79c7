"""scripts/ilc2jl-models.py: the committed models file is what the script makes, and the models
reproduce IterativeLearningControl2.jl's published NOILC result when its algorithm is rerun densely
(the C++ test test_batch_ilc_ilc2jl reads the same file with the batch library)."""
import importlib.util
import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "test" / "vectors" / "ilc2jl-double-mass.txt"


def load_script():
    spec = importlib.util.spec_from_file_location("ilc2jl_models", ROOT / "scripts" / "ilc2jl-models.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def numbers(path):
    """Every model line's numbers, per model, in file order."""
    out, cur = {}, None
    for line in path.read_text().splitlines():
        if line.startswith("model "):
            cur = out.setdefault(line.split()[1], [])
        elif cur is not None and line and not line.startswith("#"):
            cur.extend(float(v) for v in line.split())
    return out


def test_committed_file_is_what_the_script_writes(tmp_path):
    mod = load_script()
    fresh = tmp_path / "models.txt"
    mod.write(fresh, mod.models())
    a, b = numbers(fresh), numbers(COMMITTED)
    assert a.keys() == b.keys() == {"Gr_model", "Gu_model", "Gr_actual", "Gu_actual"}
    for name in a:
        x, y = np.array(a[name]), np.array(b[name])
        assert x.shape == y.shape
        # Same python-control/scipy pins: identical; another BLAS may round expm differently, so
        # 1e-12 of the largest entry (the realisation itself is fixed by python-control's code).
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(y)), name


def test_dense_rerun_reaches_the_published_norm():
    norms = load_script().check(load_script().models())
    assert all(b < a for a, b in zip(norms, norms[1:]))
    # IterativeLearningControl2.jl test/runtests.jl: norm(sol2.E[end]) ≈ 0.5615131021547797.
    # Same tolerance as the C++ test; here the law is the library's own dense solve.
    assert abs(norms[-1] - 0.5615131021547797) < 1e-9
