"""Property-based tests of the fault expression language (dftc.components.expr).

* Random ASTs of the allowed grammar parse exactly when they are within the documented limits
  (length, depth, stack, finite constants), and the compiled stack machine and the pure-Python
  evaluator then agree bit for bit at any inputs, inf and nan included.
* Every forbidden construct, injection attempt, random text or token soup gives a Program or an
  ExpressionError with one line; nothing is executed.
"""
from __future__ import annotations

import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import dftc.components.expr as expr
from dftc.components.expr import ExpressionError, evaluate_program, parse
from dftc.io.scenario import ScenarioError, from_dict, shipped

from conftest import budget, expression_strategies

VALID, ANYTHING = expression_strategies()
INPUTS = st.floats(allow_nan=True, allow_infinity=True)
FINITE_INPUTS = st.floats(-1e6, 1e6)


def vm(p, q, dq, t, tau) -> float:
    return evaluate_program(p.code, p.consts, 0, p.code.size, 0, q, dq, t, tau)


def same_float(a: float, b: float) -> bool:
    """Equal including the sign of zero; nan equals nan."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def one_line_error(text) -> str:
    with pytest.raises(ExpressionError) as info:
        parse(text)
    message = str(info.value)
    assert message and message == " ".join(message.split()), repr(message)   # one line, no stray whitespace
    return message


def expected_error(e) -> tuple[str, ...] | None:
    """The message fragments parse must give for a generated expression, None if it must parse."""
    if len(e.text) > expr.MAX_LENGTH:
        return ("characters",)
    if e.bad_const and e.depth > expr.MAX_DEPTH:
        return ("too large", "nested")       # whichever the left-first walk meets first
    if e.bad_const:
        return ("too large",)
    if e.depth > expr.MAX_DEPTH:
        return ("nested",)
    if e.stack > expr.STACK_SIZE:
        return ("stack",)
    return None


@settings(max_examples=budget(5))
@given(e=ANYTHING, point=st.tuples(INPUTS, INPUTS, INPUTS, INPUTS))
def test_generated_expressions_parse_exactly_within_the_limits(e, point):
    want = expected_error(e)
    if want is not None:
        message = one_line_error(e.text)
        assert any(w in message for w in want), (e, message)
        return
    p = parse(e.text)
    assert p.max_stack == e.stack
    a, b = vm(p, *point), p.evaluate(*point)
    assert same_float(a, b), (e.text, point, a, b)


@settings(max_examples=budget(5))
@given(e=VALID, points=st.lists(st.tuples(FINITE_INPUTS, FINITE_INPUTS, FINITE_INPUTS, FINITE_INPUTS),
                                min_size=1, max_size=5))
def test_compiled_and_python_evaluators_agree(e, points):
    assume(expected_error(e) is None)
    p = parse(e.text)
    for point in points:
        a, b = vm(p, *point), p.evaluate(*point)
        assert same_float(a, b), (e.text, point, a, b)
    if e.constant:   # no variable: one value everywhere
        values = {repr(vm(p, *point)) for point in points}
        assert len(values) == 1, (e.text, values)


FORBIDDEN = [
    "__import__('os').system('touch {sentinel}')", "open('{sentinel}', 'w')",
    "exec('import os')", "eval('q')", "compile('q', 'x', 'eval')", "getattr(q, 'real')",
    "().__class__.__bases__[0].__subclasses__()", "q.__class__", "({e}).real", "sin.__call__({e})",
    "lambda: {e}", "lambda q: {e}", "f'{{{e}}}'", "b'1'", "'{e}'", "{e} if q else {e}", "{e} < {e}",
    "{e} == {e}", "[{e}]", "({e},)", "{{{e}}}", "{{1: {e}}}", "{e}[0]", "{e} @ {e}", "{e} % {e}",
    "{e} // {e}", "~({e})", "not {e}", "{e} and {e}", "{e} or {e}", "(q := {e})", "*{e}", "**{e}",
    "sin({e}, {e})", "sin()", "atan2({e})", "min({e}, {e}, {e})", "sin(x={e})", "sin(*[{e}])",
    "foo({e})", "x + {e}", "Q + {e}", "1j * {e}", "True", "None", "...", "{e}; {e}", "import os",
    "yield {e}", "await {e}", "[x for x in (q,)]", "{e} is {e}", "{e} << 1", "{e} & 1", "{e} ^ 1",
    "{e}\n{e}", "{e} = 1", "del q", "q.__globals__", "{e}\x00", "$q", "`q`", "sin", "pi(q)", "1if q else 2",
]


@settings(max_examples=budget(5))
@given(template=st.sampled_from(FORBIDDEN), e=VALID)
def test_forbidden_constructs_are_refused_in_one_line_and_never_run(template, e, tmp_path_factory):
    sentinel = tmp_path_factory.getbasetemp() / "expr_sentinel"
    text = template.format(e=e.text, sentinel=sentinel)
    one_line_error(text)
    assert not sentinel.exists()


TOKENS = ["q", "dq", "t", "tau", "pi", "e", "x", "os", "sin", "exp", "min", "atan2", "__import__", "lambda",
          "0", "1", "2.5", "1e308", "1e999", "10", "+", "-", "*", "/", "**", "%", "//", "@", "<", "==", "(",
          ")", ",", ".", "[", "]", "{", "}", ":", "=", "'", '"', "not", "and", "if", "else", " ", "\n", "\t",
          "#", "\\", "_", "\x00", "é", "\u202e"]


@settings(max_examples=budget(5))
@given(text=st.one_of(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join), st.text(max_size=600)),
       point=st.tuples(INPUTS, INPUTS, INPUTS, INPUTS))
def test_any_text_gives_a_program_or_one_line_error(text, point):
    try:
        p = parse(text)
    except ExpressionError as exc:
        message = str(exc)
        assert message and message == " ".join(message.split()), repr(message)
        return
    assert same_float(vm(p, *point), p.evaluate(*point)), (text, point)


@given(value=st.one_of(st.integers(), st.floats(), st.binary(max_size=10), st.none(),
                       st.lists(st.text(max_size=3), max_size=3), st.dictionaries(st.text(max_size=3), st.text())))
@settings(max_examples=budget(1))
def test_non_strings_are_refused(value):
    one_line_error(value)


@pytest.mark.parametrize("text, want", [
    ("10**10**10", math.inf), ("(-10)**10**10", math.inf), ("-10**10**10", -math.inf),
    ("10**-10**10", 0.0), ("2**1024", math.inf), ("(-2)**1025", -math.inf), ("exp(exp(exp(10)))", math.inf),
    ("1e308*10", math.inf), ("1e-320/1e10", 0.0), ("log(-1)", math.nan), ("1/0", math.inf), ("0/0", math.nan),
])
def test_huge_exponents_and_overflow_follow_ieee(text, want):
    p = parse(text)
    for got in (vm(p, 0.0, 0.0, 0.0, 0.0), p.evaluate(0.0, 0.0, 0.0, 0.0)):
        assert same_float(got, want), (text, got)


@settings(max_examples=budget(1))
@given(n=st.integers(1, 249))
def test_nested_parentheses(n):
    text = "(" * n + "q" + ")" * n
    if n <= 100:   # parentheses add no depth: the expression is q
        assert parse(text).evaluate(1.5, 0, 0, 0) == 1.5
    else:          # Python's own parser stops at some nesting: a one-line error, or q
        try:
            assert parse(text).evaluate(1.5, 0, 0, 0) == 1.5
        except ExpressionError as exc:
            assert "\n" not in str(exc)


@settings(max_examples=budget(2))
@given(template=st.sampled_from(FORBIDDEN + ["1e999", "1" + "0" * 400, "q" + "+q" * 300, "-" * 60 + "q"]),
       e=VALID)
def test_scenario_refuses_a_bad_expression_naming_the_fault(template, e, tmp_path_factory):
    text = template.format(e=e.text, sentinel=tmp_path_factory.getbasetemp() / "expr_sentinel")
    raw = shipped("paper_config_a").to_dict()
    raw["faults"][0]["expression"] = text
    with pytest.raises(ScenarioError) as info:
        from_dict(raw)
    message = str(info.value)
    assert message.startswith("faults[0].expression: ") and "\n" not in message, message
