import ast
import inspect
import math

import numpy as np
import pytest
from numba import njit

import dftc.components.expr as expr
from dftc.components.expr import ExpressionError, Program, evaluate_program, pack, parse


@njit(cache=True)
def vm_batch(code, consts, start, end, cstart, q, dq, t, tau):
    out = np.empty(q.size)
    for i in range(q.size):
        out[i] = evaluate_program(code, consts, start, end, cstart, q[i], dq[i], t[i], tau[i])
    return out


def run_vm(p: Program, q, dq, t, tau):
    return vm_batch(p.code, p.consts, 0, p.code.size, 0, q, dq, t, tau)


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(1234)
    n = 300
    return (rng.uniform(-3, 3, n), rng.uniform(-5, 5, n),
            rng.uniform(0, 10, n), rng.uniform(0, 5, n))


CASES = [
    ("10*sin(2*q)*dq", lambda q, dq, t, tau: 10 * np.sin(2 * q) * dq),
    ("8", lambda q, dq, t, tau: np.full_like(q, 8.0)),
    ("2**-1", lambda q, dq, t, tau: np.full_like(q, 0.5)),
    ("-q**2", lambda q, dq, t, tau: -(q ** 2)),
    ("1/(1+q**2)", lambda q, dq, t, tau: 1 / (1 + q ** 2)),
    ("max(q, dq)*atan2(q, 1+dq**2)",
     lambda q, dq, t, tau: np.maximum(q, dq) * np.arctan2(q, 1 + dq ** 2)),
    ("min(q, -dq) - +t/2", lambda q, dq, t, tau: np.minimum(q, -dq) - t / 2),
    ("cos(t)*exp(-tau) + tan(q/4)", lambda q, dq, t, tau: np.cos(t) * np.exp(-tau) + np.tan(q / 4)),
    ("log(1+abs(dq)) * sqrt(t)", lambda q, dq, t, tau: np.log(1 + np.abs(dq)) * np.sqrt(t)),
    ("tanh(dq) + atan(q) - sign(q)*pi", lambda q, dq, t, tau: np.tanh(dq) + np.arctan(q) - np.sign(q) * np.pi),
    ("e**(-tau/2) * 3.5e-1", lambda q, dq, t, tau: np.e ** (-tau / 2) * 0.35),
    ("2**3**2 - 100/10/5", lambda q, dq, t, tau: np.full_like(q, 512.0 - 2.0)),
    ("(q - dq) * (t + tau) / (1 + t)", lambda q, dq, t, tau: (q - dq) * (t + tau) / (1 + t)),
    ("-sin(q)**2 + cos(-q)**2 - cos(2*q)", lambda q, dq, t, tau: -np.sin(q) ** 2 + np.cos(-q) ** 2 - np.cos(2 * q)),
    ("sqrt(max(0, q)) * tau**1.5 - -dq",
     lambda q, dq, t, tau: np.sqrt(np.maximum(0, q)) * tau ** 1.5 + dq),
    ("abs(q)**(1/3) * exp(sin(tau)*cos(t))",
     lambda q, dq, t, tau: np.abs(q) ** (1 / 3) * np.exp(np.sin(tau) * np.cos(t))),
]


@pytest.mark.parametrize("text, formula", CASES, ids=[c[0] for c in CASES])
def test_vm_matches_python_and_formula(text, formula, samples):
    p = parse(text)
    q, dq, t, tau = samples
    vm = run_vm(p, q, dq, t, tau)
    py = np.array([p.evaluate(*s) for s in zip(q, dq, t, tau)])
    ref = formula(q, dq, t, tau)
    np.testing.assert_allclose(vm, ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(py, ref, rtol=1e-12, atol=1e-12)
    assert 1 <= p.max_stack <= expr.STACK_SIZE
    assert p.code.dtype == np.int64 and p.consts.dtype == np.float64


EDGE = ["1/q", "q/dq", "sqrt(q)", "log(q)", "q**dq", "q**(1/3)", "exp(1000*q)",
        "10**(400*q)", "sign(q)", "min(q, dq)", "max(q, dq)", "tan(q)", "atan2(q, dq)",
        "dq**-1", "sin(q*dq)"]
EDGE_VALUES = [0.0, -0.0, 1.0, -1.0, -8.0, 2.0, 0.5, 3.0, -3.0, math.inf, -math.inf, math.nan]


@pytest.mark.parametrize("text", EDGE)
def test_ieee_edge_cases_agree(text):
    p = parse(text)
    pairs = [(a, b) for a in EDGE_VALUES for b in EDGE_VALUES]
    q = np.array([a for a, _ in pairs])
    dq = np.array([b for _, b in pairs])
    zeros = np.zeros_like(q)
    vm = run_vm(p, q, dq, zeros, zeros)
    py = np.array([p.evaluate(a, b, 0.0, 0.0) for a, b in pairs])
    np.testing.assert_array_equal(vm, py)  # treats nan == nan
    finite_or_inf = ~np.isnan(vm)
    assert np.array_equal(np.signbit(vm[finite_or_inf]), np.signbit(py[finite_or_inf]))  # -0.0, -inf


def test_documented_special_values():
    cases = {"sqrt(-1)": math.nan, "log(-1)": math.nan, "log(0)": -math.inf,
             "1/0": math.inf, "-1/0": -math.inf, "0/0": math.nan, "(-8)**(1/3)": math.nan,
             "exp(1000)": math.inf, "0**-1": math.inf}
    for text, want in cases.items():
        p = parse(text)
        vm = evaluate_program(p.code, p.consts, 0, p.code.size, 0, 0.0, 0.0, 0.0, 0.0)
        for got in (vm, p.evaluate(0, 0, 0, 0)):
            assert (math.isnan(got) and math.isnan(want)) or got == want, (text, got)


def test_pack_three_programs(samples):
    progs = [parse("10*sin(2*q)*dq"), parse("8"), parse("max(q, dq)*atan2(q, 1+dq**2) + pi*tau")]
    code, consts, offsets, const_offsets = pack(progs)
    assert code.dtype == offsets.dtype == const_offsets.dtype == np.int64
    assert consts.dtype == np.float64
    assert offsets.size == const_offsets.size == 4
    assert offsets[-1] == code.size and const_offsets[-1] == consts.size
    q, dq, t, tau = samples
    for i, p in enumerate(progs):
        vm = vm_batch(code, consts, offsets[i], offsets[i + 1], const_offsets[i], q, dq, t, tau)
        np.testing.assert_array_equal(vm, run_vm(p, q, dq, t, tau))
        py = [p.evaluate(*s) for s in zip(q, dq, t, tau)]
        np.testing.assert_allclose(vm, py, rtol=1e-12, atol=1e-12)


def test_pack_empty():
    code, consts, offsets, const_offsets = pack([])
    assert code.size == consts.size == 0
    assert offsets.tolist() == const_offsets.tolist() == [0]


REJECT = {
    "__import__('os')": "'__import__'",
    "q.real": "Attribute",
    "x": "'x'",
    "q if dq else 1": "IfExp",
    "sin(q, dq)": "sin()",
    "sin(q=1)": "keyword",
    "'a'": "'a'",
    "q[0]": "Subscript",
    "lambda: 1": "Lambda",
    "q < 1": "Compare",
    "True": "True",
    "1j": "1j",
    "": "empty",
    "   ": "empty",
    "q" + "+q" * 300: "characters",
    "q % 2": "Mod",
    "q // 2": "FloorDiv",
    "~q": "Invert",
    "not q": "Not",
    "sin": "must be called",
    "q(1)": "unknown function",
    "foo(q)": "'foo'",
    "math.sin(q)": "unknown function",
    "atan2(q)": "atan2()",
    "sin(*q)": "sin()",
    "q +": "syntax",
    "q\nq": "syntax",
    "(q,)": "Tuple",
    "[q]": "List",
    "f'{q}'": "JoinedStr",
    "q and dq": "BoolOp",
    "1" + "0" * 400: "too large",
    "1e999": "too large",
    "q * 1e309": "too large",
    "9" * 320 + ".0": "too large",
    "-" * 60 + "q": "nested",
    "q" + "+(q" * 40 + ")" * 40: "stack",
    "q\x00": "",
}


@pytest.mark.parametrize("text, token", REJECT.items(), ids=[repr(k[:20]) for k in REJECT])
def test_rejected(text, token):
    with pytest.raises(ExpressionError) as info:
        parse(text)
    message = str(info.value)
    assert message and "\n" not in message and "\r" not in message
    assert token in message
    assert isinstance(info.value, ValueError)


def test_error_message_lists_allowed_names():
    with pytest.raises(ExpressionError, match=r"unknown name 'x' \(allowed: q, dq, t, tau, pi, e\)"):
        parse("x")


def test_non_string_rejected():
    with pytest.raises(ExpressionError):
        parse(3)  # type: ignore[arg-type]


def test_program_is_frozen_and_readonly():
    p = parse("q + 1")
    with pytest.raises(AttributeError):
        p.text = "q"  # type: ignore[misc]
    with pytest.raises(ValueError):
        p.code[0] = 0
    assert p == parse("q + 1") and hash(p) == hash(parse("q + 1"))
    assert p != parse("q + 2")


def test_module_never_executes_text():
    tree = ast.parse(inspect.getsource(expr))
    called = {n.func.id for n in ast.walk(tree)
              if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert not called & {"eval", "exec", "compile", "__import__"}


@pytest.mark.parametrize("text", ["1if q else 2", "q is 1", "'\\d'", "0x1for"])
def test_parse_prints_no_warnings(text):
    """Python's SyntaxWarnings would be a second line beside the one-line error."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ExpressionError) as info:
            parse(text)
    assert not caught, [str(w.message) for w in caught]
    assert "\n" not in str(info.value)


def test_largest_finite_constant_is_kept():
    p = parse("1.7976931348623157e308")
    assert p.consts.tolist() == [1.7976931348623157e308]
