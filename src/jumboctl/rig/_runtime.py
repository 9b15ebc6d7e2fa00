"""The runtime: schedules the program's two cyclic tasks on an I/O provider (a PLC's executive).

Per supervision period Ts (N = Ts/dt fast cycles):

    supervise(t)                       program.supervise: reads the input image, decides
    N x [ motion_cycle(t_k) ;          the fast task: reads inputs, writes the output image
          provider.step(outputs) ]     the I/O provider applies the outputs, advances dt
    provider.update_loads(); provider.advance_slow(Ts)   (simulated rig only)

Fused fast path: when the provider is the simulated rig, the N fast cycles and the plant steps
run as ONE compiled call (`fused_chunk`), with the input image shared in memory between the
plant and the program (a simulated I/O card). Other providers (a bus, a test double) get the
same order cycle by cycle from Python. `compiled=False` runs the fast task through its readable
reference (`motion_cycle_ref`); a test holds both paths equal.

Real time (`realtime=True`, `speed`): each tick waits until wall time t/speed; a tick that
finishes later than watchdog_factor·Ts/speed behind schedule (or `overrun_limit` s of wall
time) is a scan overrun and trips the watchdog (all valves neutral, SAFE_STOP, WATCHDOG alarm),
as a PLC's task watchdog does. A simulated plant waits for the program, so faster than real
time the HMI keeps the real-time limit (watchdog_factor·Ts of wall time).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl._numba import ArgTable, borrowed, take1, take2, take3, view
from jumboctl.boom import GRAVITY, actuators_to_joints_nb
from jumboctl.fuzzy._lookup import PackedLUT
from jumboctl.hydraulics import PS_P, S_X
from jumboctl.rig import _drilling as dr
from jumboctl.rig import _motion as mo
from jumboctl.rig._image import InputImage, OutputImage
from jumboctl.rig._program import RigProgram
from jumboctl.rig._simrig import E_P_BLOCK, SimulatedRig, loads_nb, plant_cycle


class IOProvider(Protocol):
    """What the runtime needs of an I/O provider (the simulated rig, a bus master, a test).

    t: the provider's time (s); the runtime sets it to the cycle's time before each `step`
    (one master clock, so that time-triggered events fall in the same cycle on every path).
    """

    t: float

    def read_inputs(self, image: InputImage) -> None:
        """Fill the input image with the current signals."""

    def step(self, outputs: OutputImage) -> None:
        """Apply the output image for one fast period and advance (or wait) dt."""


@njit(cache=True, error_model="numpy")
def fused_chunk(
    n_steps: int, t0: float, dt: float, n_sub: int,
    ai: NDArray[np.float64], di: NDArray[np.float64],
    ao: NDArray[np.float64], do: NDArray[np.float64],
    mp: NDArray[np.float64], sp: NDArray[np.float64], cs: NDArray[np.float64],
    pr: NDArray[np.float64], fz: NDArray[np.float64], lut: Any, gs: NDArray[np.float64],
    pos_idx: NDArray[np.int64], valve_idx: NDArray[np.int64], lever_idx: NDArray[np.int64],
    gains: NDArray[np.float64],
    js: NDArray[np.float64], jp: NDArray[np.float64], jpe: NDArray[np.float64],
    f_ext: NDArray[np.float64],
    m_eff: NDArray[np.float64], ps: NDArray[np.float64], pq: NDArray[np.float64],
    env: NDArray[np.float64], s0: NDArray[np.float64], ratio: NDArray[np.float64],
    q_guess: NDArray[np.float64],
    cyl: NDArray[np.float64], n_boom: int, sen_src: NDArray[np.int64],
    sen_ch: NDArray[np.int64], ssp: NDArray[np.float64], sss: NDArray[np.float64],
    valve_ch: NDArray[np.int64], io_fixed: NDArray[np.int64],
    trace: NDArray[np.float64], k_trace: int,
) -> int:  # fmt: skip
    """n_steps fast cycles of program and plant (module docstring); returns the next trace row.

    trace (rows, 2 + n_actuators): t, valve_enable, valve commands (V) per cycle, written from
    row k_trace while rows remain (a (0, k) array records nothing).
    """
    # every array borrowed (jumboctl._numba): the views and calls below cost no atomic
    # reference counting; the caller holds the arrays for the whole call
    ai, di, ao, do = borrowed(ai), borrowed(di), borrowed(ao), borrowed(do)
    mp, sp, cs, pr, fz = borrowed(mp), borrowed(sp), borrowed(cs), borrowed(pr), borrowed(fz)
    lut = PackedLUT(borrowed(lut.g0), borrowed(lut.g1), borrowed(lut.table))
    gs, gains, pos_idx = borrowed(gs), borrowed(gains), borrowed(pos_idx)
    valve_idx, lever_idx = borrowed(valve_idx), borrowed(lever_idx)
    js, jp, jpe, f_ext = borrowed(js), borrowed(jp), borrowed(jpe), borrowed(f_ext)
    m_eff, ps, pq, env = borrowed(m_eff), borrowed(ps), borrowed(pq), borrowed(env)
    s0, ratio, q_guess, cyl = borrowed(s0), borrowed(ratio), borrowed(q_guess), borrowed(cyl)
    sen_src, sen_ch, ssp, sss = borrowed(sen_src), borrowed(sen_ch), borrowed(ssp), borrowed(sss)
    valve_ch, io_fixed, trace = borrowed(valve_ch), borrowed(io_fixed), borrowed(trace)
    n = mp.shape[0]
    for k in range(n_steps):
        t = t0 + k * dt
        mo.motion_cycle(
            t,
            dt,
            ai,
            di,
            ao,
            do,
            mp,
            sp,
            cs,
            pr,
            fz,
            lut,
            gs,
            pos_idx,
            valve_idx,
            lever_idx,
            gains,
        )
        if k_trace < trace.shape[0]:
            trace[k_trace, 0] = t
            trace[k_trace, 1] = do[mo.DO_VALVE_ENABLE]
            for i in range(n):
                trace[k_trace, 2 + i] = ao[valve_idx[i]]
            k_trace += 1
        plant_cycle(
            t,
            dt,
            n_sub,
            ao,
            do,
            ai,
            di,
            js,
            jp,
            jpe,
            f_ext,
            m_eff,
            ps,
            pq,
            env,
            s0,
            ratio,
            q_guess,
            cyl,
            n_boom,
            sen_src,
            sen_ch,
            ssp,
            sss,
            valve_ch,
            io_fixed,
        )
    return k_trace


F8, I8 = np.float64, np.int64
#: ArgTable layout of `fused_tick` (dtype, ndim), in order: the images ai, di, ao, do; the
#: program's fast_args (the lookup table as g0, g1, table); the plant's plant_args after its
#: input card (ai, di: the program's) without n_boom; the trace; the boom's load parameters
#: (geo, body_frame, body_mass, body_com, drill, gravity).
FUSED_SPEC: tuple[tuple[Any, int], ...] = (
    (F8, 1), (F8, 1), (F8, 1), (F8, 1),
    (F8, 2), (F8, 2), (F8, 2), (F8, 2), (F8, 2), (F8, 1), (F8, 1), (F8, 3), (F8, 1),
    (I8, 1), (I8, 1), (I8, 1), (F8, 1),
    (F8, 2), (F8, 2), (F8, 2), (F8, 1), (F8, 1), (F8, 1), (F8, 1),
    (F8, 1), (F8, 1), (F8, 1), (F8, 1), (F8, 1), (I8, 2), (I8, 1), (F8, 2), (F8, 2),
    (I8, 1), (I8, 1),
    (F8, 2),
    (F8, 1), (I8, 1), (F8, 1), (F8, 2), (F8, 1), (F8, 1),
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def fused_tick(
    tab_addr: int, n_tab: int, n_steps: int, t0: float, dt: float, n_sub: int, n_boom: int,
    k_trace: int, i_travel: int, travel: float, loads: bool,
) -> int:  # fmt: skip
    """`fused_chunk` on the arrays of an ArgTable (layout FUSED_SPEC) at address tab_addr,
    then, if ``loads``, the pose loads (`jumboctl.rig._simrig.loads_nb`, what
    SimulatedRig.update_loads does); returns the next trace row. One call of numba's
    dispatcher with scalars only: the ~40 arrays cost nothing to pass."""
    tab = view(tab_addr, (n_tab,), I8)
    k = 0
    ai, k = take1(tab, k, F8)
    di, k = take1(tab, k, F8)
    ao, k = take1(tab, k, F8)
    do, k = take1(tab, k, F8)
    mp, k = take2(tab, k, F8)
    sp, k = take2(tab, k, F8)
    cs, k = take2(tab, k, F8)
    pr, k = take2(tab, k, F8)
    fz, k = take2(tab, k, F8)
    g0, k = take1(tab, k, F8)
    g1, k = take1(tab, k, F8)
    table, k = take3(tab, k, F8)
    gs, k = take1(tab, k, F8)
    pos_idx, k = take1(tab, k, I8)
    valve_idx, k = take1(tab, k, I8)
    lever_idx, k = take1(tab, k, I8)
    gains, k = take1(tab, k, F8)
    js, k = take2(tab, k, F8)
    jp, k = take2(tab, k, F8)
    jpe, k = take2(tab, k, F8)
    f_ext, k = take1(tab, k, F8)
    m_eff, k = take1(tab, k, F8)
    ps, k = take1(tab, k, F8)
    pq, k = take1(tab, k, F8)
    env, k = take1(tab, k, F8)
    s0, k = take1(tab, k, F8)
    ratio, k = take1(tab, k, F8)
    q_guess, k = take1(tab, k, F8)
    cyl, k = take1(tab, k, F8)
    sen_src, k = take2(tab, k, I8)
    sen_ch, k = take1(tab, k, I8)
    ssp, k = take2(tab, k, F8)
    sss, k = take2(tab, k, F8)
    valve_ch, k = take1(tab, k, I8)
    io_fixed, k = take1(tab, k, I8)
    trace, k = take2(tab, k, F8)
    geo, k = take1(tab, k, F8)
    body_frame, k = take1(tab, k, I8)
    body_mass, k = take1(tab, k, F8)
    body_com, k = take2(tab, k, F8)
    drill, k = take1(tab, k, F8)
    gravity, k = take1(tab, k, F8)
    k_next = fused_chunk(
        n_steps, t0, dt, n_sub, ai, di, ao, do, mp, sp, cs, pr, fz, PackedLUT(g0, g1, table),
        gs, pos_idx, valve_idx, lever_idx, gains, js, jp, jpe, f_ext, m_eff, ps, pq, env, s0,
        ratio, q_guess, cyl, n_boom, sen_src, sen_ch, ssp, sss, valve_ch, io_fixed, trace,
        k_trace,
    )  # fmt: skip
    if loads:
        loads_nb(
            js, s0, q_guess, cyl, geo, body_frame, body_mass, body_com, drill, gravity,
            i_travel, travel, f_ext, m_eff, ratio,
        )  # fmt: skip
    return k_next


_REC_COLS = np.array([mo.CS_Y, mo.CS_R, mo.CS_U, mo.CS_MODE], dtype=np.int64)
_REC_CAP = 1024  # rows of the first block; the buffer doubles when full


@njit(cache=True)
def _record_row(
    buf: NDArray[np.float64], k: int, t: float, cs: NDArray[np.float64],
    cols: NDArray[np.int64], q_meas: NDArray[np.float64], js: NDArray[np.float64], sim: bool,
    p_supply: float, p_block: float, p_supply_meas: float, f_set: float, f: float,
) -> None:  # fmt: skip
    """Row k of the recorder's buffer: t, cs[:, cols] (by actuator), q_meas, the plant's
    piston positions js[:, S_X] (NaN without a simulated plant), then the five scalars."""
    row = buf[k]
    row[0] = t
    n = cs.shape[0]
    m = cols.shape[0]
    c = 1
    for i in range(n):
        for j in range(m):
            row[c] = cs[i, cols[j]]
            c += 1
    for j in range(q_meas.shape[0]):
        row[c] = q_meas[j]
        c += 1
    for i in range(n):
        row[c] = js[i, S_X] if sim else np.nan
        c += 1
    row[c] = p_supply
    row[c + 1] = p_block
    row[c + 2] = p_supply_meas
    row[c + 3] = f_set
    row[c + 4] = f


@dataclass
class Recorder:
    """Signals recorded once per supervision tick (SI). Arrays via `arrays()`.

    Each tick writes one row of a preallocated float buffer (controller columns, measured
    joints, the simulated plant's piston positions and pressures; no array per tick, the
    buffer doubles when full) and appends the state name; the true joint angles are computed
    from the piston positions once, in `arrays()` (s = s0 + ratio·x,
    jumboctl.boom.actuators_to_joints_nb).
    """

    names: tuple[str, ...]
    states: list[str] = field(default_factory=list)
    _buf: Any = None
    _sim: SimulatedRig | None = None

    def add(self, rt: Runtime) -> None:
        """Append one row from the runtime's program and (if simulated) the true plant."""
        pg = rt.program
        k = len(self.states)
        if self._buf is None:
            self._sim = rt.provider if isinstance(rt.provider, SimulatedRig) else None
            n = pg.cs.shape[0]
            self._buf = np.empty((_REC_CAP, 1 + 4 * n + pg.q_meas.shape[0] + n + 5))
        elif k == self._buf.shape[0]:
            big = np.empty((2 * k, self._buf.shape[1]))
            big[:k] = self._buf
            self._buf = big
        sim = self._sim
        rd = pg.readings
        if sim is None:
            _record_row(
                self._buf, k, rt.t, pg.cs, _REC_COLS, pg.q_meas, pg.cs, False, math.nan,
                math.nan, rd.p_supply, pg.pump.f_cmd, rd.frequency,
            )  # fmt: skip
        else:
            _record_row(
                self._buf, k, rt.t, pg.cs, _REC_COLS, pg.q_meas, sim.js, True, sim.ps[PS_P],
                sim.env[E_P_BLOCK], rd.p_supply, pg.pump.f_cmd, rd.frequency,
            )  # fmt: skip
        self.states.append(pg.state)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """{'t', 'x', 'ref', 'u', 'mode', 'q_meas', 'q_true', 'p_supply', 'p_block',
        'p_supply_meas', 'f_set', 'f', 'state'} as numpy arrays (rows = ticks)."""
        k = len(self.states)
        if k == 0:
            return {}
        b = self._buf[:k]
        n = len(self.names)
        nq = b.shape[1] - 1 - 5 * n - 5
        ctl = b[:, 1 : 1 + 4 * n].reshape(k, n, 4)
        c = 1 + 4 * n
        q_meas = b[:, c : c + nq].copy()
        x = b[:, c + nq : c + nq + n]
        sc = b[:, c + nq + n :]
        out: dict[str, NDArray[Any]] = {
            "t": b[:, 0].copy(),
            "x": ctl[:, :, 0].copy(),
            "ref": ctl[:, :, 1].copy(),
            "u": ctl[:, :, 2].copy(),
            "mode": ctl[:, :, 3].copy(),
            "q_meas": q_meas,
            "p_supply_meas": sc[:, 2].copy(),
            "f_set": sc[:, 3].copy(),
            "f": sc[:, 4].copy(),
            "state": np.array(self.states),
        }
        sim = self._sim
        if sim is not None:
            nb = sim.n_boom
            q = np.empty((k, nb))
            guess = np.asarray(sim.cfg.motion.q_park, dtype=float).copy()
            for r in range(k):
                s_k = sim.s0[:nb] + sim.ratio[:nb] * x[r, :nb]
                guess = actuators_to_joints_nb(s_k, sim.cyl, guess)
                q[r] = guess
            out["q_true"] = q
            out["p_supply"] = sc[:, 0].copy()
            out["p_block"] = sc[:, 1].copy()
        return out


def trajectory_table(rec: dict[str, NDArray[Any]], names: tuple[str, ...]) -> dict[str, Any]:
    """Recorder arrays as flat named columns (SI, unit in the name): t_s, <joint>_rad|m_true and
    _meas, x_<actuator>_m, ref_<actuator>_m, valve_<actuator>_V, mode_<actuator>,
    p_supply_Pa, p_block_Pa, p_supply_meas_Pa, f_set_Hz, f_Hz, state."""
    from jumboctl.boom import JOINT_NAMES

    cols: dict[str, Any] = {"t_s": rec["t"]}
    for j, jn in enumerate(JOINT_NAMES):
        unit = "m" if j in (2, 6) else "rad"  # q3, q7 prismatic
        if "q_true" in rec:
            cols[f"{jn}_{unit}_true"] = rec["q_true"][:, j]
        cols[f"{jn}_{unit}_meas"] = rec["q_meas"][:, j]
    for i, n in enumerate(names):
        cols[f"x_{n}_m"] = rec["x"][:, i]
        cols[f"ref_{n}_m"] = rec["ref"][:, i]
        cols[f"valve_{n}_V"] = rec["u"][:, i]
        cols[f"mode_{n}"] = rec["mode"][:, i].astype(int)
    for k, unit in (("p_supply", "Pa"), ("p_block", "Pa"), ("p_supply_meas", "Pa"),
                    ("f_set", "Hz"), ("f", "Hz")):  # fmt: skip
        if k in rec:
            cols[f"{k}_{unit}"] = rec[k]
    cols["state"] = rec["state"]
    return cols


def write_trajectory(
    path: str | Path, rec: dict[str, NDArray[Any]], names: tuple[str, ...]
) -> Path:
    """Write `trajectory_table` as CSV (by suffix .csv) or Parquet (otherwise), atomically."""
    from jumboctl._io import atomic_write

    cols = trajectory_table(rec, names)
    p = Path(path)
    if p.suffix.lower() == ".csv":
        import csv

        def write(tmp: Path) -> None:
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(cols)
                for row in zip(*(np.asarray(v).tolist() for v in cols.values()), strict=True):
                    w.writerow(row)

        return atomic_write(p, write)
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({k: np.asarray(v) for k, v in cols.items()})
    return atomic_write(p, lambda tmp: pq.write_table(table, tmp))


class Runtime:
    """Runs a `RigProgram` on an I/O provider (module docstring).

    compiled: fast task compiled (fused with the plant on a SimulatedRig) or the reference;
    record: keep a `Recorder` of every tick; trace_cycles: rows of the per-cycle valve trace.
    """

    def __init__(
        self,
        program: RigProgram,
        provider: IOProvider,
        *,
        compiled: bool = True,
        record: bool = True,
        trace_cycles: int = 0,
        realtime: bool = False,
        speed: float = 1.0,
        overrun_limit: float | None = None,
    ) -> None:
        self.program = program
        self.provider = provider
        self.compiled = compiled
        self.realtime = realtime
        self.speed = speed
        #: wall-time lateness of a tick that trips the watchdog (s; None: watchdog_factor·Ts/speed)
        self.overrun_limit = overrun_limit
        self.t = float(getattr(provider, "t", 0.0))
        iomap = program.iomap
        self.fused = compiled and isinstance(provider, SimulatedRig)
        #: the pose loads in the fused call (unless a subclass has its own update_loads)
        self._fold_loads = self.fused and (
            type(provider).update_loads is SimulatedRig.update_loads  # type: ignore[attr-defined]
        )
        if self.fused:
            sim = provider  # share the simulated input card with the program
            self.inputs = sim.inputs  # type: ignore[attr-defined]
            if program.drill is not None and sim.drilling is not None:  # type: ignore[attr-defined]
                program.drill.dai = sim.drilling.dai  # type: ignore[attr-defined]
        else:
            self.inputs = iomap.new_inputs()
            provider.read_inputs(self.inputs)
        self.outputs = iomap.new_outputs()
        self.recorder: Recorder | None = Recorder(program.names) if record else None
        self.trace = np.zeros((trace_cycles, 2 + len(program.names)))
        self.k_trace = 0
        self._table: ArgTable | None = None
        self._drill_table: ArgTable | None = None  # drill_tick's (jumboctl.rig._drilling)
        self.wall_fast = 0.0
        self.wall_super = 0.0
        self.ticks = 0
        self._wall0: float | None = None
        self.overruns = 0
        #: lateness (wall s) of the newest overrun
        self.last_overrun = 0.0

    def _fused_arrays(self) -> tuple[Any, ...]:
        """The arrays of `fused_tick`, in FUSED_SPEC's order (the same objects every tick
        unless the program or the plant replaced one: then the ArgTable is made again)."""
        pg = self.program
        sim: SimulatedRig = self.provider  # type: ignore[assignment]
        fa = pg.fast_args()
        pa = sim.plant_args()
        if len(fa) != 11 or len(pa) != 21:  # a new argument: FUSED_SPEC and fused_tick too
            raise RuntimeError("fast_args / plant_args changed: update FUSED_SPEC and fused_tick")
        lut = fa[5]
        P = sim.boom.params
        return (
            self.inputs.ai, self.inputs.di, self.outputs.ao, self.outputs.do, *fa[:5], lut.g0,
            lut.g1, lut.table, *fa[6:], *pa[2:14], *pa[15:], self.trace, P.geo, P.body_frame,
            P.body_mass, P.body_com, P.drill, GRAVITY,
        )  # fmt: skip

    def _drill_arrays(self) -> tuple[Any, ...]:
        """The arrays of `jumboctl.rig._drilling.drill_tick`, in DRILL_SPEC's order."""
        pg = self.program
        sim: SimulatedRig = self.provider  # type: ignore[assignment]
        d, sd = pg.drill, sim.drilling
        fa = pg.fast_args()
        pa = sim.plant_args()
        lut = fa[5]
        return (
            self.inputs.ai, self.inputs.di, self.outputs.ao, self.outputs.do, *fa[:5], lut.g0,
            lut.g1, lut.table, *fa[6:], *pa[2:14], *pa[15:], d.dc, d.dp, d.dai, d.sc_p, d.dsc,
            d.geo, d.dout, sd.ds, sd.rock, dr.DRILL_SOURCES, sd.dsp, sd.dss,
        )  # fmt: skip

    def warm_drilling(self) -> None:
        """Load the drilling path's compiled code (`drill_tick` with no cycles: nothing
        changes), so that a real-time runtime's first hole does not load it inside a tick."""
        pg = self.program
        sim = self.provider
        if not self.fused or pg.drill is None or getattr(sim, "drilling", None) is None:
            return
        tab = ArgTable(self._drill_arrays(), dr.DRILL_SPEC)
        d = pg.drill
        dr.drill_tick(tab.address, tab.size, 0, self.t, pg.dt, sim.n_sub, 1, sim.n_boom, d.it,
                      d.ch_pa, d.ch_pb)  # type: ignore[attr-defined]  # fmt: skip

    def _fast(self, n_steps: int, loads: bool = False) -> None:
        """n_steps fast cycles; with ``loads`` (a fused tick) the plant's pose loads after
        them in the same compiled call (SimulatedRig.update_loads, otherwise the tick's)."""
        pg = self.program
        dt = pg.dt
        if pg.drill is not None and pg.drill.active and getattr(self.provider, "drilling", None):
            self._fast_drilling(n_steps)
            return
        if self.fused:
            sim: SimulatedRig = self.provider  # type: ignore[assignment]
            arrays = self._fused_arrays()
            tab = self._table
            if tab is None or not tab.matches(arrays):
                tab = self._table = ArgTable(arrays, FUSED_SPEC)
            self.k_trace = fused_tick(
                tab.address, tab.size, n_steps, self.t, dt, sim.n_sub, sim.n_boom, self.k_trace,
                sim.i_travel, sim.travel, loads,
            )  # fmt: skip
            sim.t = self.t + n_steps * dt
        else:
            cycle = mo.motion_cycle if self.compiled else mo.motion_cycle_ref
            args = pg.fast_args()
            for k in range(n_steps):
                t = self.t + k * dt
                cycle(
                    t, dt, self.inputs.ai, self.inputs.di, self.outputs.ao, self.outputs.do, *args
                )
                if self.k_trace < self.trace.shape[0]:
                    row = self.trace[self.k_trace]
                    row[0] = t
                    row[1] = self.outputs.do[mo.DO_VALVE_ENABLE]
                    row[2:] = self.outputs.ao[pg.valve_idx]
                    self.k_trace += 1
                self.provider.t = t  # the runtime's clock is the master clock
                self.provider.step(self.outputs)
                self.provider.read_inputs(self.inputs)
        self.t += n_steps * dt

    def _fast_drilling(self, n_steps: int) -> None:
        """The fast cycles while drilling (jumboctl.rig._drilling): `drill_tick` (`drill_chunk`
        on an ArgTable) fused, or `drill_cycle_ref` per cycle (the valve trace is not recorded
        while drilling)."""
        pg = self.program
        sim: SimulatedRig = self.provider  # type: ignore[assignment]
        d = pg.drill
        sd = sim.drilling
        dt = pg.dt
        idle = sd.n_sub_idle if sd.n_sub_idle > 0 else sim.n_sub
        if self.fused:
            arrays = self._drill_arrays()
            tab = self._drill_table
            if tab is None or not tab.matches(arrays):
                tab = self._drill_table = ArgTable(arrays, dr.DRILL_SPEC)
            dr.drill_tick(
                tab.address, tab.size, n_steps, self.t, dt, sim.n_sub, idle, sim.n_boom, d.it,
                d.ch_pa, d.ch_pb,
            )  # fmt: skip
            sim.t = self.t + n_steps * dt
        else:
            from jumboctl.hydraulics._drilling import drill_plant, drill_plant_ref

            cycle = mo.motion_cycle if self.compiled else mo.motion_cycle_ref
            ctl = dr.drill_control if self.compiled else dr.drill_control_ref
            plant = drill_plant if self.compiled else drill_plant_ref
            for k in range(n_steps):
                dr.drill_cycle_ref(self, self.t + k * dt, dt, pg, sim, cycle, ctl, plant)
        self.t += n_steps * dt

    def tick(self) -> None:
        """One supervision period: supervise, then the fast cycles, then the slow plant."""
        pg = self.program
        w0 = time.perf_counter()
        pg.supervise(self.t, self.inputs, self.outputs)
        w1 = time.perf_counter()
        self._fast(pg.steps_per_tick, loads=self._fold_loads)
        w2 = time.perf_counter()
        if isinstance(self.provider, SimulatedRig):
            sd = self.provider.drilling
            if sd is not None and pg.drill is not None and pg.drill.active:
                # while drilling the boom is parked and the drill creeps (cm/s): the pose loads
                # are refreshed every loads_every-th tick (jumboctl.rig._drilling)
                if self.ticks % sd.loads_every == 0:
                    self.provider.update_loads()
                    sd.ds[9] = self.provider.f_ext[self.provider.i_travel]  # DS_FGRAV
            elif not self._fold_loads:  # else the fused call did them
                self.provider.update_loads()
            self.provider.advance_slow(pg.ts)
        if self.recorder is not None:
            self.recorder.add(self)
        self.wall_super += (w1 - w0) + (time.perf_counter() - w2)
        self.wall_fast += w2 - w1
        self.ticks += 1
        if self.realtime:
            self._pace()

    def _pace(self) -> None:
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - self.t / self.speed
        due = self._wall0 + self.t / self.speed
        late = now - due
        limit = self.overrun_limit
        if limit is None:
            limit = self.program.cfg.timing.watchdog_factor * self.program.ts / self.speed
        if late > limit:
            self.overrun(late)
            self._wall0 = now - self.t / self.speed
        elif late < 0:
            time.sleep(-late)

    def overrun(self, late: float) -> None:
        """A tick started ``late`` s of wall time behind schedule: count it and trip the
        program's watchdog (its next supervision tick goes to SAFE_STOP)."""
        self.overruns += 1
        self.last_overrun = late
        gs = self.program.gs
        gs[mo.GS_WATCHDOG] = 1.0
        gs[mo.GS_LATE] = max(gs[mo.GS_LATE], late)  # the WATCHDOG alarm's value (wall s)

    def stall(self, duration: float) -> None:
        """Run the fast task for ``duration`` (s) WITHOUT supervision ticks (a hung
        supervision task: the test of the watchdog)."""
        n = max(1, round(duration / self.program.dt))
        self._fast(n)

    def run(self, duration: float) -> None:
        """Run for ``duration`` seconds of rig time (whole supervision periods)."""
        if not (math.isfinite(duration) and duration >= 0.0):
            from jumboctl.errors import ParameterError

            raise ParameterError("duration", duration, "a finite number of seconds >= 0")
        n = math.ceil(duration / self.program.ts - 1e-9)
        for _ in range(n):
            self.tick()

    def run_until(self, predicate: Any, timeout: float) -> bool:
        """Tick until predicate(runtime) holds or ``timeout`` s pass; returns predicate's value."""
        t_end = self.t + timeout
        while self.t < t_end - 1e-12:
            if predicate(self):
                return True
            self.tick()
        return bool(predicate(self))

    def run_move(self, timeout: float | None = None) -> bool:
        """Tick until the program has no move in progress; True if the last move is done."""
        pg = self.program
        lim = (
            timeout
            if timeout is not None
            else (pg.move.deadline - self.t + 1.0 if pg.move else 0.0)
        )
        self.run_until(lambda rt: rt.program.move is None, lim)
        return bool(pg.moves) and pg.moves[-1].state == "done"

    def start_up(self, timeout: float = 10.0) -> bool:
        """Reset, start the pump and wait until the rig is ACTIVE; True on success."""
        self.tick()
        self.program.reset()
        self.tick()
        self.program.pump_start()
        return self.run_until(lambda rt: rt.program.state == "active", timeout)
