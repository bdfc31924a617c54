"""The hot-path modules call no BLAS dot product on the weights (the multi-threaded trap).

OpenBLAS runs ``np.vdot`` of more than 10,000 entries, and ``np.dot(A, x)`` of 9,216
or more, on all its threads; in the fast loop that cost 1.6–8.6 ms a call on a loaded
2-core machine (``mrms/control/_serial.py``; ``benchmarks/bench_blas_trap.py``). The
norms and row sums of the weights go through :mod:`mrms.control._serial` instead.
This test reads the modules' source: every ``np.vdot``/``np.dot``/``np.inner`` call,
direct or through a local alias (``dot = np.dot``), must be one of the allowed ones
below, each with its reason; a new one fails until it is either routed through
``_serial`` or allowed here with a reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLAS = {"dot", "vdot", "inner"}

_MATMUL = "a matrix product of team-sized matrices (dgemm), not a reduction over weights"
#: module -> {call as ``ast.unparse`` writes it: why it may call BLAS}
ALLOWED: dict[str, dict[str, str]] = {
    "mrms/control/_kernels.py": {
        "dot(stack, e, out=he)": "(37)-(39): [H^-1; r_f H^T; -r_l b^T] E; " + _MATMUL,
        "dot(he_f, kmat, out=tau3)": "H^-1 E [Kp; Kv]; " + _MATMUL,
        "dot(he_g, pmat, out=grad)": "(42), (44): ... E [P21; P22]; " + _MATMUL,
        "np.dot(self._h_inv, rhs, out=self._tau3)": "PD law, H^-1 (n x n) times (n, m); "
                                                    + _MATMUL,
    },
    "mrms/control/_features.py": {},
    "mrms/control/neuro.py": {},
    "mrms/control/adaptive.py": {},
    "mrms/sim/_divergence.py": {},
    "mrms/sim/_recorder.py": {},
}


def blas_calls(source: str) -> list[str]:
    """The BLAS dot calls of ``source`` (``np.dot(...)`` or an alias bound to one)."""
    tree = ast.parse(source)
    aliases: set[str] = set()
    for node in ast.walk(tree):          # dot = np.dot; dot, mul = (np.dot, np.multiply)
        if isinstance(node, ast.Assign):
            for target in node.targets:
                pairs = (zip(target.elts, node.value.elts, strict=False)
                         if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
                         else [(target, node.value)])
                for t, v in pairs:
                    if (isinstance(t, ast.Name) and isinstance(v, ast.Attribute)
                            and v.attr in BLAS):
                        aliases.add(t.id)
    calls = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if (isinstance(f, ast.Attribute) and f.attr in BLAS
                and isinstance(f.value, ast.Name) and f.value.id in {"np", "numpy"}) or (
                isinstance(f, ast.Name) and f.id in aliases):
            calls.append(ast.unparse(node))
    return calls


@pytest.mark.parametrize("module", sorted(ALLOWED))
def test_hot_path_modules_call_no_blas_dot_but_the_allowed_ones(module: str) -> None:
    found = blas_calls((ROOT / module).read_text(encoding="utf-8"))
    allowed = ALLOWED[module]
    new = [c for c in found if c not in allowed]
    assert not new, (f"{module} calls BLAS directly: {new}; use mrms.control._serial "
                     f"(bound_square_sum / bound_matvec / square_sum) or allow it in "
                     f"{Path(__file__).name} with the reason")
    gone = sorted(set(allowed) - set(found))
    assert not gone, f"allowed calls no longer in {module} (remove them here): {gone}"


def test_the_check_catches_direct_and_aliased_calls() -> None:
    """Positive control: the forms the kernels used before are found."""
    src = ("import numpy as np\n"
           "def f(both, theta_f, prod, ones, sq):\n"
           "    dot, multiply, vdot = (np.dot, np.multiply, np.vdot)\n"
           "    norm2 = vdot(both, both)\n"
           "    np.dot(prod, ones, out=sq)\n"
           "    return np.vdot(theta_f, theta_f) + np.inner(ones, ones) + multiply(1, 2)\n")
    assert sorted(blas_calls(src)) == sorted([
        "vdot(both, both)", "np.dot(prod, ones, out=sq)", "np.vdot(theta_f, theta_f)",
        "np.inner(ones, ones)"])


def test_every_listed_module_exists() -> None:
    assert all((ROOT / m).is_file() for m in ALLOWED)
