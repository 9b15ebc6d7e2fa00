"""Tests of jumboctl.fuzzy.export: generated C compiled and called through ctypes equals the
Python engine; generated Structured Text parses with an independent IEC 61131-3 parser
(blark); PLCopen XML holds the same function blocks; the generated C controller closes the
`paper` scenario's loop with the Python controller's step metrics."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from jumboctl.control._fuzzy_pid import FuzzyPID, FuzzyPIDParams
from jumboctl.control._pid import PIDParams
from jumboctl.errors import ParameterError
from jumboctl.fuzzy import FIS, MembershipFunction, Rule, Variable, paper_fuzzy_pid, read_fis
from jumboctl.fuzzy._lookup import to_lookup_table
from jumboctl.fuzzy.export import controller_files, fis_files, write_files
from jumboctl.fuzzy.export._build import CFis, CFuzzyPID, build_shared, compiler
from jumboctl.fuzzy.export._common import pid_constants, st_num
from jumboctl.fuzzy.export._plcopen import NS

DATA = Path(__file__).parent / "data"
needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler on this machine")


def _build(files: dict[str, str], where: Path) -> Path:
    paths = write_files(files, where)
    return build_shared([p for p in paths if p.suffix == ".c"], where / "lib.so")


def _mixed_fis(defuzz: str, and_m: str, or_m: str, imp: str, agg: str) -> FIS:
    """Two inputs covering every MF type the C export evaluates, NOT clauses, OR rules,
    weights, a negated consequent and a rule that acts on one output only."""
    x = Variable(
        "x",
        (0.0, 10.0),
        (
            MembershipFunction("tri", "trimf", (0, 2, 5)),
            MembershipFunction("trap", "trapmf", (1, 3, 4, 8)),
            MembershipFunction("g2", "gauss2mf", (1.0, 4.0, 0.7, 6.0)),
            MembershipFunction("sig", "sigmf", (1.5, 5.0)),
            MembershipFunction("ds", "dsigmf", (2.0, 3.0, 1.0, 7.0)),
            MembershipFunction("ps", "psigmf", (2.0, 3.0, -1.0, 7.0)),
        ),
    )
    y = Variable(
        "y",
        (-1.0, 1.0),
        (
            MembershipFunction("s", "smf", (-0.5, 0.5)),
            MembershipFunction("z", "zmf", (-0.6, 0.2)),
            MembershipFunction("pi", "pimf", (-0.8, -0.2, 0.1, 0.9)),
            MembershipFunction("ls", "linsmf", (-0.3, 0.4)),
            MembershipFunction("lz", "linzmf", (-0.4, 0.6)),
            MembershipFunction("g", "gaussmf", (0.3, 0.0)),
        ),
    )
    outs = (
        Variable("u", (0.0, 1.0), tuple(
            MembershipFunction(f"u{i}", "trimf", (c - 0.3, c, c + 0.3))
            for i, c in enumerate((0.0, 0.3, 0.6, 1.0))
        )),
        Variable("v", (-2.0, 2.0), (
            MembershipFunction("lo", "trapmf", (-2, -2, -1, 0)),
            MembershipFunction("hi", "gaussmf", (0.5, 1.0)),
        )),
    )
    rules = (
        Rule((1, 1), (1, 1)),
        Rule((2, -2), (2, 0), 0.7),
        Rule((3, 3), (3, 2), 1.0, 2),
        Rule((-4, 4), (4, -1)),
        Rule((5, 0), (0, 2), 0.5),
        Rule((6, 5), (1, 2), 1.0, 2),
        Rule((0, 6), (-3, 1)),
    )
    return FIS(
        "mixed", "mamdani", (x, y), outs, rules, and_m, or_m, imp, agg, defuzz_method=defuzz
    )


# ----------------------------------------------------------------------------- C, fuzzy system


@needs_cc
@pytest.mark.parametrize(
    "methods",
    [
        ("centroid", "min", "max", "min", "max"),
        ("bisector", "prod", "probor", "prod", "sum"),
        ("mom", "min", "probor", "prod", "probor"),
        ("som", "prod", "max", "min", "max"),
        ("lom", "min", "max", "min", "sum"),
    ],
)
def test_c_exact_form_equals_the_engine(tmp_path: Path, methods: tuple[str, ...]) -> None:
    fis = _mixed_fis(*methods)
    lib = _build(fis_files(fis, "c", "exact"), tmp_path)
    X = np.random.default_rng(7).uniform([-1, -1.2], [11, 1.2], (400, 2))
    X[:5] = [[0, -1], [10, 1], [2, 0.0], [5, 0.2], [-1, 1.2]]  # edges, peaks, outside
    Y, status = CFis(lib, "mixed", 2, 2).evaluate(X)
    ref = fis.evaluate(X, out_of_range="none", no_rule_fired="none", empty_output="none")
    np.testing.assert_allclose(Y, ref, rtol=0, atol=1e-12)
    # The status bits agree with the reference path's own diagnosis of out-of-range inputs.
    outside = ((X < [0, -1]) | (X > [10, 1])).any(axis=1)
    np.testing.assert_array_equal((status & 1) != 0, outside)


@needs_cc
def test_c_exact_form_of_a_sugeno_file_equals_the_engine(tmp_path: Path) -> None:
    fis = read_fis(DATA / "tippersg.fis")
    name = fis_files(fis, "c", "exact")
    lib = _build(name, tmp_path)
    ident = next(iter(name))[:-2]
    lo = [v.range[0] for v in fis.inputs]
    hi = [v.range[1] for v in fis.inputs]
    X = np.random.default_rng(3).uniform(lo, hi, (300, fis.n_inputs))
    Y, _ = CFis(lib, ident, fis.n_inputs, fis.n_outputs).evaluate(X)
    np.testing.assert_allclose(Y, fis.evaluate(X), rtol=0, atol=1e-12)


@needs_cc
def test_c_paper_fis_exact_and_lookup_forms(tmp_path: Path) -> None:
    fis = paper_fuzzy_pid()
    X = np.random.default_rng(11).uniform(-3.6, 3.6, (1500, 2))
    exact = _build(fis_files(fis, "c", "exact"), tmp_path / "exact")
    Y, status = CFis(exact, "paper_fuzzy_pid", 2, 3).evaluate(X)
    np.testing.assert_allclose(Y, fis.evaluate(X, out_of_range="none"), rtol=0, atol=1e-12)
    lut = _build(fis_files(fis, "c", "lut", lut_points=21), tmp_path / "lut")
    Yl, sl = CFis(lut, "paper_fuzzy_pid", 2, 3).evaluate(X)
    table = to_lookup_table(fis, 21)
    np.testing.assert_allclose(Yl, table.evaluate(X), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(sl, status & 1)  # clamped exactly where out of range
    inside = (np.abs(X) <= 3).all(axis=1)
    err = np.abs(Yl - fis.evaluate(X, out_of_range="none"))[inside].max(axis=0)
    assert np.all(err <= table.max_error)  # the bound stated in the generated header
    text = fis_files(fis, "c", "lut", lut_points=21)["paper_fuzzy_pid.c"]
    assert ", ".join(f"{e:.3g}" for e in table.max_error) in text


def test_exact_export_refuses_gbellmf_and_st_refuses_exact_sugeno() -> None:
    fis = read_fis(DATA / "tipper.fis")
    bell = dataclasses.replace(
        fis,
        inputs=(
            dataclasses.replace(
                fis.inputs[0], mfs=(MembershipFunction("b", "gbellmf", (2, 4, 5)),)
            ),
            fis.inputs[1],
        ),
        rules=(Rule((1, 1), (1,)),),
    )
    with pytest.raises(ParameterError, match="gbellmf"):
        fis_files(bell, "c", "exact")
    with pytest.raises(ParameterError, match="Sugeno"):
        fis_files(read_fis(DATA / "tippersg.fis"), "st", "exact")
    assert "FUNCTION_BLOCK FB_" in fis_files(fis, "st", "exact")["tipper.st"]  # Mamdani: exact
    with pytest.raises(ParameterError, match="format"):
        fis_files(fis, "vhdl")


# ----------------------------------------------------------------------------- C, fuzzy PID


def _params(**kw: object) -> FuzzyPIDParams:
    pid = {"ts": 1e-3, "kp": 5.5, "ki": 8.9, "kd": 0.42, "tf": 0.01, "u_min": -10.0,
           "u_max": 10.0, **kw.pop("pid", {})}  # type: ignore[dict-item]
    return FuzzyPIDParams(pid=PIDParams(**pid), signal_scale=20.0, **kw)  # type: ignore[arg-type]


def _drive(ctrl: object, n: int = 600) -> np.ndarray:
    """Run a controller on a deterministic r, y sequence with manual/auto and a NaN fault."""
    rng = np.random.default_rng(5)
    t = np.arange(n) * 1e-3
    r = np.where(t > 0.05, 1.0, 0.0)
    y = 0.8 * (1 - np.exp(-t / 0.1)) + 0.01 * rng.standard_normal(n)
    rows = []
    for k in range(n):
        if k == 200:
            ctrl.set_manual(2.5)  # type: ignore[attr-defined]
        if k == 260:
            ctrl.set_auto()  # type: ignore[attr-defined]
        yk = float("nan") if k == n - 5 else y[k]
        u = ctrl.update(r[k], yk)  # type: ignore[attr-defined]
        rows.append((u, ctrl.kp, ctrl.ki, ctrl.kd))  # type: ignore[attr-defined]
    return np.array(rows)


@needs_cc
@pytest.mark.parametrize(
    ("kw", "atol"),
    [
        ({"use_lookup_table": True, "lut_points": 15}, 1e-13),
        ({}, 1e-12),
        ({"gain_update": "accumulating", "ec_mode": "difference", "kp_max": 20.0}, 1e-12),
        ({"fuzzy_error": "y-r", "pid": {"anti_windup": "back_calculation", "tt": 0.05,
                                        "derivative": "tustin", "b": 0.5, "c": 0.0}}, 1e-12),
        # the noise treatment of issue 14: ec filter, deadband on E, gain rate limits
        ({"ec_filter_tau": 0.01, "e_deadband": 0.3, "kp_rate_max": 200.0,
          "ki_rate_max": 40.0, "kd_rate_max": 5.0}, 1e-12),
        ({"ec_filter_tau": 0.02, "use_lookup_table": True, "lut_points": 15,
          "kp_rate_max": 100.0}, 1e-13),
    ],
)
def test_c_fuzzy_pid_equals_the_python_controller(
    tmp_path: Path, kw: dict[str, object], atol: float
) -> None:
    params = _params(**kw)
    fis = paper_fuzzy_pid()
    lib = _build(controller_files(params, fis, "c", "ctl"), tmp_path)
    got = _drive(CFuzzyPID(lib, "ctl"))
    want = _drive(FuzzyPID(params, fis, backend="compiled"))
    np.testing.assert_allclose(got, want, rtol=0, atol=atol)
    assert got[-5, 0] == 0.0 and got[-1, 0] == 0.0  # the fault latches the output at 0
    assert np.ptp(got[:200, 1]) > 1.0  # the fuzzy correction really moved Kp


@needs_cc
def test_generated_c_controller_closes_the_paper_loop_like_python(tmp_path: Path) -> None:
    from jumboctl.fuzzy.export._loop import run_with_controller
    from jumboctl.sim import load_scenario, simulate
    from jumboctl.sim._analysis import compute_metrics
    from jumboctl.sim._run import build_run, rule_base

    sc = load_scenario("paper")
    setup = build_run(sc, "fuzzy")
    lib = _build(controller_files(setup.fuzzy, rule_base(sc.controller.fuzzy_error), "c"), tmp_path)
    res = run_with_controller(setup, CFuzzyPID(lib, "fuzzy_pid"))
    ref = simulate(sc, "fuzzy")
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=1e-9)
    got, want = compute_metrics(res, sc), compute_metrics(ref, sc)
    assert got.keys() == want.keys()
    for key in want:
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-12), key
    assert 0.2 < got["rise_time"] < 0.5  # a real step response, not a flat line


def test_pid_constants_refuse_an_unknown_controller_option() -> None:
    params = _params()
    fis = paper_fuzzy_pid()
    consts = pid_constants(params, fis)
    assert consts["KE"] == 0.01 and consts["U_MAX"] == 10.0 and consts["KP_MAX"] == np.inf

    class Newer:
        def pack(self, fis: FIS) -> np.ndarray:
            return np.append(params.pack(fis), 0.3)  # an option this generator does not know

    with pytest.raises(ParameterError, match=f"UNNAMED_{params.pack(fis).size}"):
        pid_constants(Newer(), fis)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- ST, PLCopen


def test_st_literals_are_iec_reals() -> None:
    assert st_num(1e-05) == "1.0E-05"
    assert st_num(-3.0) == "-3.0"
    assert st_num(float("inf")) == "1.7976931348623157E+308"
    assert float(st_num(0.1).replace("E", "e")) == 0.1


_BLARK_CHILD = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (1024**3, 1024**3))  # the 1 GB the export promises
import blark
r = blark.parse_source_code(open(sys.argv[1]).read())
if r.exception is not None:
    sys.exit(f"blark: {r.exception}")
for c in r.tree.children:
    print(c.data, c.children[1] if c.data == "function_declaration" else c.children[2])
"""


def test_default_structured_text_export_parses_with_blark(tmp_path: Path) -> None:
    """The DEFAULT ST export (exact inference, as `sim export-controller` writes it) parses
    with blark in a child process under a 1 GiB address-space limit (the time it takes is
    measured by benchmarks/bench_st_parse.py, not here)."""
    pytest.importorskip("blark")
    from jumboctl.sim import load_scenario
    from jumboctl.sim._run import build_run, rule_base

    sc = load_scenario("paper")  # what `jumboctl sim export-controller paper` writes
    params = build_run(sc, "fuzzy").fuzzy
    # the scenario evaluates its fuzzy system exactly (issue 25); the ST is exact inference too
    assert not params.use_lookup_table
    st = controller_files(params, rule_base(sc.controller.fuzzy_error), "st", "ctl")["ctl.st"]
    assert "ARRAY[0..11162]" not in st
    src = tmp_path / "ctl.st"
    src.write_text(st)
    proc = subprocess.run([sys.executable, "-c", _BLARK_CHILD, str(src)], capture_output=True,
                          text=True, timeout=600, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == [
        "function_declaration", "FB_ctl_fis_MF", "function_block_type_declaration",
        "FB_ctl_fis", "function_block_type_declaration", "FB_ctl",
    ]  # fmt: skip
    # A syntax error is caught: the parser is not accepting anything.
    blark = pytest.importorskip("blark")
    fn = st[: st.index("END_FUNCTION\n") + len("END_FUNCTION\n")]
    assert blark.parse_source_code(fn).exception is None
    assert blark.parse_source_code(fn.replace(" THEN\n", "\n", 1)).exception is not None


def test_exact_structured_text_computes_what_the_engine_computes() -> None:
    """The exported FB, run by a small ST interpreter, equals the Python engine (MATLAB
    evalfis semantics) to rounding, including out-of-range inputs and the STATUS bits."""
    from _st_interp import Machine

    fis = paper_fuzzy_pid()
    st = controller_files(_params(), fis, "st", "ctl")["ctl.st"]
    m = Machine(st)
    fb = m.instance("FB_CTL_FIS")
    X = np.array([[0.0, 0.0], [0.37, -1.21], [-2.5, 2.9], [3.0, -3.0], [1.7, 0.45],
                  [-0.8, -2.2], [3.4, 0.1], [-9.0, 9.0]])  # fmt: skip
    got = []
    for x0, x1 in X:
        m.call(fb, X0=float(x0), X1=float(x1))
        got.append([*fb["Y"]["data"], fb["STATUS"]])
    got_a = np.array(got)
    want = fis.evaluate(X, num_sample_points=101, out_of_range="none")
    np.testing.assert_allclose(got_a[:, :3], want, rtol=0, atol=1e-13)
    outside = (np.abs(X) > 3).any(axis=1)
    np.testing.assert_array_equal(got_a[:, 3], np.where(outside, 1, 0))
    assert np.ptp(got_a[:, 0]) > 1.0  # real outputs, not a constant


def test_exact_structured_text_other_methods_and_negation() -> None:
    """prod / probor / sum aggregation, NOT clauses, OR rules, weights and bisector: the
    exported FB equals the engine as well."""
    from _st_interp import Machine

    base = read_fis(DATA / "tipper.fis")
    rules = (Rule((1, -2), (1,), 0.5, 2), Rule((-3, 1), (-2,), 1.0, 1), Rule((2, 0), (3,), 0.8, 1))
    for methods in ({"and_method": "prod", "or_method": "probor", "imp_method": "prod",
                     "agg_method": "sum", "defuzz_method": "bisector"},
                    {"agg_method": "probor", "defuzz_method": "mom"},
                    {"defuzz_method": "lom"}, {"defuzz_method": "som"}):  # fmt: skip
        fis = dataclasses.replace(base, rules=rules, **methods)
        st = fis_files(fis, "st", "exact")["tipper.st"]
        m = Machine(st)
        fb = m.instance("FB_TIPPER")
        X = np.array([[1.0, 2.0], [5.0, 8.0], [9.5, 0.5]])
        got = []
        for x in X:
            m.call(fb, X0=float(x[0]), X1=float(x[1]))
            got.append(list(fb["Y"]["data"]))
        want = fis.evaluate(X, num_sample_points=101, out_of_range="none")
        np.testing.assert_allclose(np.array(got), want, rtol=0, atol=1e-12, err_msg=str(methods))


def test_plcopen_xml_of_the_default_export_holds_the_mf_function() -> None:
    xml = controller_files(_params(), paper_fuzzy_pid(), "plcopen", "ctl")["ctl.xml"]
    root = ET.fromstring(xml)
    pous = {p.get("name"): p.get("pouType") for p in root.iter(f"{{{NS}}}pou")}
    assert pous == {"FB_ctl_fis_MF": "function", "FB_ctl_fis": "functionBlock",
                    "FB_ctl": "functionBlock"}  # fmt: skip
    fn = next(p for p in root.iter(f"{{{NS}}}pou") if p.get("name") == "FB_ctl_fis_MF")
    assert fn.find(f"{{{NS}}}interface/{{{NS}}}returnType/{{{NS}}}LREAL") is not None


class _STFuzzyPID:
    """The exported FB_<name> run by the ST interpreter, with the controller API of _drive."""

    def __init__(self, st: str, name: str) -> None:
        from _st_interp import Machine

        self.m = Machine(st)
        self.fb = self.m.instance(f"FB_{name.upper()}")
        self.manual, self.u_manual = False, 0.0

    def set_manual(self, u: float) -> None:
        self.manual, self.u_manual = True, u

    def set_auto(self) -> None:
        self.manual = False

    def update(self, r: float, y: float) -> float:
        self.m.call(self.fb, R=float(r), Y=float(y), MANUAL=self.manual, U_MANUAL=self.u_manual)
        self.kp, self.ki, self.kd = self.fb["KP"], self.fb["KI"], self.fb["KD"]
        return float(self.fb["U"])


def test_structured_text_fuzzy_pid_equals_the_python_controller() -> None:
    params = _params(use_lookup_table=True, lut_points=15, ec_filter_tau=0.01, e_deadband=0.3,
                     kp_rate_max=200.0)  # fmt: skip
    fis = paper_fuzzy_pid()
    st = _lut_controller_st(params, fis)
    got = _drive(_STFuzzyPID(st, "ctl"), n=400)
    want = _drive(FuzzyPID(params, fis, backend="compiled"), n=400)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.ptp(got[:200, 1]) > 1.0  # the fuzzy correction really moved Kp


def _lut_controller_st(params: FuzzyPIDParams, fis: FIS, name: str = "ctl") -> str:
    """The ST of the fuzzy PID on the lookup-table FB (the form `fis export --form lut`
    writes; controller_files writes exact inference for a Mamdani system)."""
    from jumboctl.fuzzy.export import _st
    from jumboctl.fuzzy.export._common import fis_block

    block = fis_block(fis, "lut", params.lut_points, name=f"{name}_fis")
    return _st.fis_st(block) + "\n" + _st.pid_st(name, _st.fis_fb_name(block), params, fis)


def test_plcopen_xml_holds_both_function_blocks() -> None:
    from jumboctl.fuzzy.export._plcopen import plcopen_xml

    params = _params(use_lookup_table=True, lut_points=5)
    fis = paper_fuzzy_pid()
    st = _lut_controller_st(params, fis)
    xml = plcopen_xml(st, "ctl")
    root = ET.fromstring(xml)
    pous = {p.get("name"): p for p in root.iter(f"{{{NS}}}pou")}
    assert list(pous) == ["FB_ctl_fis", "FB_ctl"]
    fb = pous["FB_ctl_fis"]
    inputs = [v.get("name") for v in fb.find(f"{{{NS}}}interface/{{{NS}}}inputVars")]
    assert inputs == ["X0", "X1"]
    table = next(v for v in fb.iter(f"{{{NS}}}variable") if v.get("name") == "T")
    values = [float(e.get("value").replace("E", "e")) for e in table.iter(f"{{{NS}}}simpleValue")]
    np.testing.assert_array_equal(values, to_lookup_table(fis, 5).packed.table.ravel())
    body = fb.find(f"{{{NS}}}body/{{{NS}}}ST/{{http://www.w3.org/1999/xhtml}}p").text
    assert body is not None and body.strip() in st
    assert "tf := g_kd / (g_kp * C_N);" in pous["FB_ctl"].find(f"{{{NS}}}body")[0][0].text


@needs_cc
def test_c_exact_multi_output_sugeno_with_unused_consequents(tmp_path: Path) -> None:
    x = Variable("x", (0, 1), (MembershipFunction("lo", "trimf", (0, 0, 1)),
                               MembershipFunction("hi", "trimf", (0, 1, 1))))
    y1 = Variable("y1", (0, 10), (MembershipFunction("c", "constant", (8.0,)),))
    y2 = Variable("y2", (0, 10), (MembershipFunction("c", "linear", (2.0, 1.0)),))
    rules = (Rule((1,), (1, 1)), Rule((2,), (0, 1), 0.5))
    fis = FIS("two", "sugeno", (x,), (y1, y2), rules, defuzz_method="wtaver")
    lib = _build(fis_files(fis, "c", "exact"), tmp_path)
    X = np.linspace(-0.2, 1.2, 57)[:, None]
    Y, _ = CFis(lib, "two", 1, 2).evaluate(X)
    ref = fis.evaluate(X, out_of_range="none", no_rule_fired="none", backend="reference")
    np.testing.assert_allclose(Y, ref, rtol=0, atol=1e-12)


@needs_cc
def test_generated_c_calls_no_library_function_but_exp_and_fabs(tmp_path: Path) -> None:
    import shutil
    import subprocess

    if shutil.which("nm") is None:
        pytest.skip("no nm to list the undefined symbols")
    files = controller_files(_params(), paper_fuzzy_pid(), "c")  # exact inference
    files.update(fis_files(_mixed_fis("centroid", "min", "max", "min", "max"), "c", "exact"))
    lib = _build(files, tmp_path)  # every MF kernel, the defuzzifiers and the fuzzy PID
    out = subprocess.run(["nm", "-D", "--undefined-only", str(lib)], capture_output=True,
                         text=True, check=True).stdout
    used = {line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()}
    used -= {"__cxa_finalize", "_ITM_registerTMCloneTable", "_ITM_deregisterTMCloneTable",
             "__gmon_start__", "__stack_chk_fail"}
    assert used <= {"exp", "fabs"}, used  # no malloc, no pow, no printf
    assert "exp" in used


def test_names_from_a_fis_never_become_code() -> None:
    """A name or comment that closes a C or ST comment, or holds a newline, stays inside the
    comment it is printed in (issue 21: a .fis comment reached the generated C as code)."""
    base = read_fis(DATA / "tipper.fis")
    evil = "x */ int evil = 1; /* \n#include <stdio.h>\n *) Y[0] := 99.0; (*"
    fis = dataclasses.replace(
        base, name=evil, inputs=(dataclasses.replace(base.inputs[0], name=evil), base.inputs[1])
    )
    for fmt, form in (("c", "exact"), ("c", "lut"), ("st", "exact"), ("st", "lut")):
        for text in fis_files(fis, fmt, form, lut_points=5).values():
            assert "int evil = 1; /*" not in text.replace("* /", "").split("*/")[-1]
            assert "\n#include <stdio.h>" not in text
            assert "*/ int evil" not in text and "*) Y[0] := 99.0" not in text
            opened = text.count("/*") if fmt == "c" else text.count("(*")
            closed = text.count("*/") if fmt == "c" else text.count("*)")
            assert opened == closed  # every comment closes exactly once
