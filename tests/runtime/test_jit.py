"""numba started without SciPy's linear algebra: a run leaves `scipy.linalg` unimported, and numba's linear algebra
and SciPy's still work afterwards in the same process."""

import json
import subprocess
import sys

import numpy as np


def _fresh(code: str) -> dict:
    """Run `code` in a fresh interpreter (nothing imported yet); it prints one JSON object."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    return json.loads(out.stdout.splitlines()[-1])


def test_a_run_does_not_import_scipy_linalg():
    """The plant's kernels compiled or loaded and run for half a second of a scenario, the recording written."""
    code = """
import json, sys, tempfile
from pathlib import Path
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
with tempfile.TemporaryDirectory() as tmp:
    result = run_scenario(load_scenario("line", ["path.legs_m=[[0.05, 0.0]]", "path.pause_s=0"]),
                          RunOptions(out=Path(tmp) / "line.mcap", writer_process=False))
print(json.dumps({"ticks": result["ticks"], "linalg": "scipy.linalg" in sys.modules}))
"""
    seen = _fresh(code)
    assert seen["ticks"] > 40 and seen["linalg"] is False


def test_numba_and_scipy_linear_algebra_still_work_afterwards():
    """After the start-up, a kernel with `np.dot` and `np.linalg.solve` compiles (numba then imports SciPy's BLAS
    itself) and agrees with SciPy, imported as usual."""
    a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]]
    b = [1.0, 2.0, 3.0]
    code = f"""
import json
import numpy as np
from cranehil.runtime.jit import njit

@njit
def kernel(a, b):
    return np.dot(a, b), np.linalg.solve(a, b)

a, b = np.array({a!r}), np.array({b!r})
dot, solved = kernel(a, b)
import scipy.linalg
print(json.dumps({{"dot": dot.tolist(), "solved": solved.tolist(), "scipy": scipy.linalg.solve(a, b).tolist()}}))
"""
    seen = _fresh(code)
    assert np.allclose(seen["dot"], [4.0 + 2.0 + 1.5, 1.0 + 6.0 + 0.6, 0.5 + 0.4 + 6.0])
    assert np.allclose(np.array(a) @ seen["solved"], b) and np.allclose(seen["solved"], seen["scipy"])


def test_a_module_is_hidden_from_the_starting_thread_only():
    """While numba starts, another thread (a Dask worker's, say) imports `scipy.linalg` as usual."""
    code = """
import json, threading
from cranehil.runtime.jit import _hidden
seen = {}
with _hidden("colorsys"):
    try:
        import colorsys
        seen["starting"] = "imported"
    except ImportError:
        seen["starting"] = "hidden"
    other = threading.Thread(target=lambda: seen.update(other=__import__("colorsys").__name__))
    other.start()
    other.join()
print(json.dumps(seen))
"""
    assert _fresh(code) == {"starting": "hidden", "other": "colorsys"}


def test_an_edit_that_moves_a_kernel_leaves_no_stale_cache_files(tmp_path):
    """numba names a kernel's cache files after its line: moved by an edit, the old ones would stay for good."""
    module = tmp_path / "kernels.py"
    body = "from cranehil.runtime.jit import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
    code = (f"import json, sys, pathlib; sys.path.insert(0, {str(tmp_path)!r}); import kernels; kernels.twice(2.0); "
            f"cache = pathlib.Path({str(tmp_path)!r}, '__pycache__'); "
            f"print(json.dumps(sorted(p.name for p in cache.glob('*.nb[ic]'))))")

    def cache_files() -> list[str]:
        return _fresh(code)

    module.write_text(body)
    first = cache_files()
    assert first and all(".twice-3." in name for name in first), first   # the kernel at line 3
    module.write_text("# moved down a line by an edit\n" + body)
    second = cache_files()
    assert second and all(".twice-4." in name for name in second), second   # line 3's files are gone


def test_a_kernel_package_recompiles_the_callers_of_an_edited_module(tmp_path):
    """numba checks only a kernel's own module: a caller in another module would keep the old callee cached."""
    package = tmp_path / "kernelpack"
    package.mkdir()
    (package / "__init__.py").write_text(
        "from pathlib import Path\nfrom cranehil.runtime.jit import compiled_together, njit\nfrom .callee import f\n"
        "@njit(cache=True)\ndef g(x):\n    return 10 * f(x)\n"
        "compiled_together(Path(__file__).parent)\n")
    code = f"import json, sys; sys.path.insert(0, {str(tmp_path)!r}); import kernelpack; print(kernelpack.g(1))"

    def called() -> int:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
        return int(out.stdout.split()[-1])

    (package / "callee.py").write_text("from cranehil.runtime.jit import njit\n@njit(cache=True)\ndef f(x):\n"
                                       "    return x + 1\n")
    assert called() == 20
    (package / "callee.py").write_text("from cranehil.runtime.jit import njit\n@njit(cache=True)\ndef f(x):\n"
                                       "    return x + 2\n")
    assert called() == 30   # g recompiled against the edited f, not loaded from its cache
