"""The readme of every FMU folder, as modelica/Reference-FMUs keeps them: ``fmus/<Model>/README.md``.

Each readme is generated from the *built* FMU's modelDescription.xml (so it shows what an
importing tool sees: every variable with causality, type, unit, start, min/max and description),
plus

* the equations the FMU implements, with the thesis's equation numbers: a hand-written block
  between the markers ``<!-- equations -->`` and ``<!-- /equations -->``. Regeneration keeps the
  block as it is in the readme; a new FMU starts from :data:`EQUATIONS` (the four base FMUs) or
  else from its slave script's module docstring, to be edited by hand;
* a plot of the reference outputs ``<Model>_ref.csv`` against time (and, where the FMU has x/y
  outputs, as a track), written beside the readme as ``<Model>_ref.png``;
* how to run it alone with fmpy, and the recorded input/reference CSVs its component test
  (tests/test_components.py) compares against.

    python -m auvnav.cosim.fmudocs [--build-dir build] [MODEL ...]   # regenerate

Folders of ``fmus/`` starting with ``_`` are not FMUs. :func:`check_readme` says what is stale.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from ..columns import read_columns
from .paths import DEFAULT_BUILD_DIR

__all__ = ["EQUATIONS", "render_readme", "write_readme", "plot_reference", "generate",
           "check_readme", "model_folders"]

BEGIN, END = "<!-- equations -->", "<!-- /equations -->"
STEP = 0.0225

#: the equations section of the base FMUs (seed only: the readme's block is kept on regeneration)
EQUATIONS = {
    "Vehicle": """\
The horizontal-plane model of the NPS Phoenix (thesis **Eq. 2.1-2.3**, AUVPOSIT.m, parameters
identified in Appendix A), driven by motor speed u1 [rpm] and rudder u2 [deg, + left]:

    x' = v cos(theta) + cx        y' = v sin(theta) + cy          (Eq. 2.1, 2.2; current Ch. IV.B.1)
    v' = -a1 v + b1 u1            theta' = r      r' = -a2 r + b2 u2   (Eq. 2.3)

Discretised exactly with a zero-order hold over the step (c2d in AUVPOSIT.m; an Euler step is
unstable for the scan's reading a1 = 508.4). Defaults: a1 = 0.5084 1/s, b1 = 0.001667 ft/s^2/rpm
(the reading chosen of Eq. 2.3, whose decimal points the scan lost: v = 0.00328 ft/s per rpm),
a2 = b2 = 1.
On board (MAIN*.m): velocimeter `speed_measured = v (1 + 0.05 n)`, compass
`heading_measured = theta + 0.5 deg n`, n ~ N(0, 1) from the `seed`. `rpm_applied`,
`rudder_applied` are the inputs applied over the last step; `acceleration` (v') and
`acceleration_lateral` (v r) are the noise-free body-axis accelerations for the
acceleration-measured navigator (**Eq. 2.12**).
With `use_schedule` the inputs come from the built-in schedule (rpm, two commanded turns, as the
SIMULINK model allowed); otherwise from `rpm_command` and `rudder_command`.
""",
    "Sonar": """\
The Tritech ST1000 scanning sonar of the simulations (thesis **Appendix B**, SONAR*.m): the
head turns 0.9 deg per 0.0225 s step (40 deg/s, one 360 deg scan = 400 pings =
9 s) from 0 deg, relative to the vehicle. Each ping casts the beam against the true world
(`world[i]` slots, describing functions of **Eq. 2.4, 4.2-4.4**, Fig. 4.6) and returns

    range   = rho (1 + sigma_r n)        (rho: distance to the first surface; sigma_r = 0.0225 pool)
    bearing = head + sigma_b n           (sigma_b = 0.45 deg)

Nothing within [range_min, range_max] = [1, 160] ft gives range 0 (no return). The navigator
turns (range, bearing) into inertial axes with the compass (**Eq. 2.8-2.10**). Reverberation
(the thesis's real pool data, **Ch. III.C**): per ping, with probabilities `p_dropout`,
`p_false_in`, `p_false_out` (all 0 by default), no return, a false return short of the wall or a
multipath return beyond it. `head` is the head angle of the next ping, `surface` the code of the
surface the beam is on (10 i + j: world slot i, j a rectangle's wall; 0 nothing in range).

The sonar holds the true world, so it also gives the vehicle's `clearance`: the distance from
(x, y) to the nearest true surface (a line, a wall segment, a circle's rim, a rectangle's walls),
with `clearance_surface` its surface code. A step whose straight move reaches a surface (a ray
cast along the move) is a collision: from then on the clearance is negative (minus the distance
to the surface hit, at least 1e-12 ft) and our master stops the run ("vehicle hit <surface> at
t = ... s"). No noise is drawn for it.
""",
    "Navigator": """\
The LMS estimator on the potential-function map (thesis **Eq. 2.11-2.15**, MAINSQ.m,
MAINOPEN.m). The map (`map[i]` slots) is B = prod_i P_i (**Eq. 2.4**), squashed to
V = F(B / lambda), F(z) = (1 - e^-z) / (1 + e^-z) (**Eq. 2.5, 2.6**). Each ping:

    pdot  = v_m [cos theta_m, sin theta_m]
    s_hat = p_hat[n-1] + pdot Ts + T s              (tip of the sonar vector, Eq. 2.8-2.10)
    c     = -mu V(s_hat) grad V(s_hat) (.) w         (gradient descent on V^2, Eq. 2.11)
    p_hat[n] = p_hat[n-1] + Ts (pdot + c)

w = [1, 1] (`weighting` 0, MAINOPEN), [sin a, cos a], a = atan(|dy| / |dx|) between consecutive
tips (`weighting` 1, MAINSQ: the wall's orientation), or from the orientation of the nearest
modeled surface (`weighting` 2, MODELSIM). Local convergence: **Eq. 2.13-2.15**.
`mode` 1 (**Eq. 2.12**, CONVTEST.m case 2) measures acceleration instead of velocity: a velocity
estimate v_hat' = a_m - mu2 V grad V (inputs `acceleration`, `acceleration_lateral`, start
`vx0`, `vy0`) replaces pdot. `table` looks V and grad V up in a grid pre-computed over the map
(MODELSIM.m), interpolated bilinearly.
Outputs: the estimate (x, y), the velocity it dead-reckoned with (vx, vy), the estimated border
point s_hat of the latest return (border_x, border_y; their start values until the first
return) and |c| (correction).
""",
    "Smoother": """\
The one-scan smoothing filter (thesis **Appendix D**, **Eq. D.3**, FILTXY.m) on both coordinates:

    y[n] = y[n-1] + (x[n] - x[n-N]) / N,   N = window = 400 (one scan)

with the window filled with the initial estimate. It removes the raw estimate's staircase.
**Causal**, as Appendix D's prose reads it (a filter with "a time delay": each output averages the
previous 400 data points): an FMU in a running loop has only the past. So the output describes
the vehicle (N - 1) Ts / 2 = 4.49 s ago (pool: 1.43 ft from the true position at the same instant,
0.10 ft at its `t_ref`). FILTXY.m runs the filter offline over the whole record and keeps
`yout(600:long+399)`, the output advanced by 199 samples: a nearly centred average (200 samples
before to 199 after). That reading is `auvnav smooth RESULTS.csv` after a run (pool: 0.11 ft).

`t_ref`, the time the smoothed value describes, is the mean of the sample times in the window:
the pre-filled samples at the start time t0, sample n at t0 + n sample_period (the end of its
doStep, the time its input describes under a Gauss-Seidel master; under Jacobi one sample
earlier). With K of the N samples real, the last at t_last,

    t_ref = (K (t_last - (K - 1) Ts / 2) + (N - K) t0) / N,   t_last - (N - 1) Ts / 2 once K = N.

t0 is the start time of fmi2SetupExperiment / fmi3EnterInitializationMode (the pythonfmu3 FMU is
not told it: 0 in Initialization Mode) and, from the first doStep on, that doStep's time.
""",
    "SlidingObserver": """\
The sliding-mode observer of thesis **Ch. V** (**Eq. 5.7-5.9**, SLIDEOBS.m, SMOBS.m), with the
Navigator's connectors so it takes the Navigator's place in a system. Per axis, a return off a
wall at X_w gives the measured position X_w - s (s: the sonar vector in inertial axes, **Eq.
2.8-2.10**), and

    e1 = x1_hat - (X_w - s)
    x1_hat' = x2_hat - k1 sign(e1)        x2_hat' = -k2 sign(e1)        (k1 = 2, k2 = 4)

with the sliding condition |e2(0)| < k1 (**Eq. 5.9**), stepped with explicit Euler at the ping
interval as the listing does. SMOBS.m (2-D): returns off the left/right walls update the x pair,
off the top/bottom walls the y pair; the other pair dead-reckons on the measured velocity
(`dead_reckoning` 1) or on its own velocity estimate (0, as the listing). `wall_source` says
whether the wall is inferred by casting the beam in the map (0) or taken from the sonar's
`surface` code (1). The map holds axis-parallel walls only. Outputs: the estimates x, y, vx, vy,
the border point of the latest return (border_x, border_y), |k1 sign(e1)| (correction), the
sliding error e1 of the latest corrected pair and the code of the wall it used (wall).
""",
    "Playback": """\
Replays a recorded sonar ping log in the Sonar's place: the real-data run of the thesis
(**Fig. 3.3, 3.4**, WITHDATA.m: bearing and range every 0.045 s from the NPS Phoenix in the
6 x 6 m test pool, no velocity or heading). Log: CSV `time, bearing_deg, range_ft`, range 0 = no
return. Each step outputs the latest ping at or before the step's end (sample and hold) and its
log time `ping_time`; before the first ping, no return and `ping_time` -1. No equations of its
own: run it at the log's interval (0.045 s).
""",
    "EkfNavigator": """\
An extended Kalman filter in the LMS Navigator's place: the baseline the thesis compares its
estimator with in words only (**Ch. I, VI**: "comparable to a Kalman filter"). State
s = [x, y, vx, vy]; per step dt:

    predict   s <- F s,  P <- F P F^T + Q           (constant velocity, white acceleration)
    velocity  v_m = vx cos th_m + vy sin th_m,  0 = -vx sin th_m + vy cos th_m   (two scalar updates)
    range     z = rho_m against h(p) = the range along the beam phi = th_m + bearing_m to the first
              modeled surface (**Eq. 2.8-2.10**, a ray cast against the map, **Eq. 2.4**);
              d rho / d p = -g / (g . d), g = grad P_i at the hit point, d = beam direction

Joseph-form updates with chi-square gating; buoys (circles) are handled as point targets. The
same map parameters `map[i].*` as the Navigator; deterministic (no seed). See auvnav/ekf.py.
Outputs as the Navigator's (x, y, border_x, border_y, correction) plus the filter's position
standard deviation `position_sigma` and the count of `rejected` returns.
""",
}


def model_folders(fmus_dir: Path | str | None = None) -> dict[str, Path]:
    """``{Model: fmus/<Model>}`` for every FMU folder (with a slave script), sorted."""
    from .build import discover_slaves

    return {name: script.parent for name, script in discover_slaves(fmus_dir).items()}


# --------------------------------------------------------------------------- pieces
def _cell(value) -> str:
    if value is None or value == "":
        return ""
    text = str(value).replace("|", "\\|").replace("\n", " ")
    return text


def _fmt_num(value) -> str:
    """A start/min/max value as the model description writes it."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value).strip()


def _variables(md) -> list[dict]:
    rows = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        rng = ""
        if v.min is not None or v.max is not None:
            rng = f"{_fmt_num(v.min) if v.min is not None else ''} .. {_fmt_num(v.max) if v.max is not None else ''}"
        start = v.start
        if v.type == "Boolean" and start is not None:
            start = str(start).lower()
        rows.append({"name": v.name, "causality": v.causality, "type": v.type,
                     "variability": v.variability, "unit": unit or "",
                     "start": "" if start is None else (_fmt_num(start) if v.type != "Boolean" else start),
                     "range": rng, "description": v.description or ""})
    return rows


def _seed_equations(name: str, folder: Path) -> str:
    if name in EQUATIONS:
        return EQUATIONS[name]
    import ast

    scripts = sorted(folder.glob("auvnav_*.py"))
    doc = ""
    if scripts:
        try:
            doc = ast.get_docstring(ast.parse(scripts[0].read_text(encoding="utf-8"))) or ""
        except SyntaxError:
            doc = ""
    doc = doc.strip() or f"(Describe the equations of {name} here, with the thesis's equation numbers.)"
    return doc + "\n"


def _existing_equations(readme: Path) -> str | None:
    if not readme.is_file():
        return None
    text = readme.read_text(encoding="utf-8")
    m = re.search(re.escape(BEGIN) + r"\n(.*?)" + re.escape(END), text, re.DOTALL)
    return m.group(1) if m else None


def plot_reference(name: str, ref_csv: Path, png: Path) -> Path | None:
    """``<Model>_ref.png``: every reference output against time; with x/y outputs also the track."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = read_columns(ref_csv)
    t = cols.pop("time", None)
    if t is None or not cols:
        return None
    track = "x" in cols and "y" in cols
    names = list(cols)
    n = len(names)
    ncols_ts = 1
    fig_h = max(3.0, 1.25 * n + 0.8)
    if track:
        fig, axes = plt.subplots(n, 2, figsize=(10, fig_h), squeeze=False,
                                 gridspec_kw={"width_ratios": [1.6, 1]})
        gs = axes[0, 1].get_gridspec()
        for ax in axes[:, 1]:
            ax.remove()
        ax_track = fig.add_subplot(gs[:, 1])
        ts_axes = axes[:, 0]
    else:
        fig, axes = plt.subplots(n, ncols_ts, figsize=(7.5, fig_h), squeeze=False, sharex=True)
        ts_axes = axes[:, 0]
    for ax, col in zip(ts_axes, names):
        ax.plot(t, cols[col], lw=0.9)
        ax.set_ylabel(col, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    ts_axes[-1].set_xlabel("time [s]", fontsize=8)
    if track:
        ax_track.plot(cols["x"], cols["y"], lw=1.0, label="x, y")
        if "border_x" in cols and "border_y" in cols:
            ax_track.plot(cols["border_x"], cols["border_y"], ".", ms=1.2, alpha=0.4, label="border_x, border_y")
        ax_track.plot(cols["x"][0], cols["y"][0], "o", ms=4, label="start")
        ax_track.set_aspect("equal", adjustable="datalim")
        ax_track.set_xlabel("x [ft]", fontsize=8)
        ax_track.set_ylabel("y [ft]", fontsize=8)
        ax_track.tick_params(labelsize=7)
        ax_track.grid(alpha=0.3)
        ax_track.legend(fontsize=7, loc="best")
        ax_track.set_title("track", fontsize=9)
    fig.suptitle(f"{name}: reference outputs ({ref_csv.name}, {t[-1]:g} s of the pool scenario)", fontsize=10)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90, metadata={"Software": None})
    plt.close(fig)
    return png


def _requirements(fmu_path: Path) -> list[str]:
    """The package lines of the FMU's resources/requirements.txt (none when it has none)."""
    import zipfile

    with zipfile.ZipFile(fmu_path) as z:
        try:
            text = z.read("resources/requirements.txt").decode()
        except KeyError:
            return []
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]


def render_readme(name: str, fmu_path: Path, folder: Path, equations: str | None = None) -> str:
    """The readme text of FMU ``name`` (``fmu_path`` the built FMU, ``folder`` = fmus/<name>)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    rows = _variables(md)
    eq = equations if equations is not None else (_existing_equations(folder / "README.md")
                                                  or _seed_equations(name, folder))
    if not eq.endswith("\n"):
        eq += "\n"
    in_csv, ref_csv = folder / f"{name}_in.csv", folder / f"{name}_ref.csv"
    png = folder / f"{name}_ref.png"
    cs = md.coSimulation
    de = md.defaultExperiment
    counts = {c: sum(1 for r in rows if r["causality"] == c) for c in ("parameter", "input", "output")}
    init_inputs = sorted({d.name for u in md.initialUnknowns for d in (u.dependencies or [])
                          if d.causality == "input"})
    out: list[str] = []
    w = out.append
    w(f"# {name}\n")
    w("<!-- Generated by `python -m auvnav.cosim.fmudocs` from the built FMU's modelDescription.xml;\n"
      "     edit only the equations block (kept on regeneration). -->\n")
    w(f"{md.description or ''}\n")
    w("| | |\n|---|---|")
    w(f"| FMI | {md.fmiVersion} co-simulation, model identifier `{cs.modelIdentifier}` |")
    w(f"| generated by | {md.generationTool or ''} (slave script `{_script_name(folder)}`, core package `_auvnav_core`) |")
    if de is not None:
        w(f"| default experiment | start {de.startTime} s, stop {de.stopTime} s, step {de.stepSize} s |")
    w(f"| variables | {counts['parameter']} parameters, {counts['input']} inputs, {counts['output']} outputs |")
    w(f"| FMU state | get/set {'yes' if cs.canGetAndSetFMUstate else 'no'}, serialize {'yes' if cs.canSerializeFMUstate else 'no'} |")
    reqs = _requirements(fmu_path)
    needs = f"with {', '.join(reqs)}" if reqs else "(standard library only: no numpy)"
    w(f"| runs on | the host's Python >= 3.11 {needs} (pythonfmu bundles no interpreter; `resources/requirements.txt`, "
      "`pythonfmu deploy -f`) |")
    period = next((v for v in md.modelVariables if v.name == "sample_period"), None)
    if period is None:
        step_text = "any (variable communication step sizes)"
    elif cs.canHandleVariableCommunicationStepSize:
        step_text = (f"any: it advances whole `sample_period`s ({period.start} s) inside each doStep and carries "
                     "the remainder")
    else:
        step_text = (f"`sample_period` ({period.start} s) only: canHandleVariableCommunicationStepSize=\"false\"; "
                     "any other step is refused, logged with Error status, then fmi2Fatal (FMI 2) / fmi3Error (FMI 3)")
    w(f"| communication step | {step_text} |")
    w("| initialization | outputs are `initial=\"calculated\"`: correct in Initialization Mode as soon as the "
      "parameters are set; a failed setup (a parameter out of range) ends exitInitializationMode with "
      "fmi2Fatal / fmi3Fatal (pythonfmu gives no fmi2Error), the reason logged with Error status even "
      "with logging off |")
    w("")
    w("## Equations\n")
    w(BEGIN)
    out.append(eq.rstrip("\n"))
    w(END)
    w("")
    if ref_csv.is_file() and png.is_file():
        w("## Reference outputs\n")
        w(f"![{name} reference outputs]({png.name})\n")
        w(f"`{ref_csv.name}`: the outputs the core classes compute from the recorded inputs "
          f"`{in_csv.name}` with the default parameters (the pool scenario), one row per 0.0225 s step.\n")
    w("## Variables\n")
    w("Outputs are computed in doStep only (no direct feedthrough: ModelStructure lists every output "
      "with `dependencies=\"\"`) and, at initialization, from the parameters (InitialUnknowns: every "
      "output, depending on the parameters" + (" and the inputs " + ", ".join(f"`{x}`" for x in init_inputs)
                                               if init_inputs else "") + "). Unit `1` is dimensionless by declaration.\n")
    w("| name | causality | type | unit | start | min .. max | description |")
    w("|---|---|---|---|---|---|---|")
    order = {"input": 0, "output": 1, "parameter": 2}
    for r in sorted(rows, key=lambda r: order.get(r["causality"], 3)):
        w(f"| `{r['name']}` | {r['causality']} | {r['type']} | {_cell(r['unit'])} | {_cell(r['start'])} "
          f"| {_cell(r['range'])} | {_cell(r['description'])} |")
    w("")
    w("## Running it alone\n")
    inputs = [r["name"] for r in rows if r["causality"] == "input"]
    h = de.stepSize if de is not None and de.stepSize else "0.0225"
    stop = "18" if ref_csv.is_file() else (de.stopTime if de is not None and de.stopTime else "72")
    outputs = [r["name"] for r in rows if r["causality"] == "output"]
    w("Build it with `auvnav build` (writes `build/" + name + ".fmu`), then, in a Python >= 3.11 with numpy "
      "and fmpy:\n")
    w("```python")
    w("import numpy as np")
    w("from fmpy import simulate_fmu")
    if inputs and in_csv.is_file():
        w(f'inp = np.genfromtxt("fmus/{name}/{in_csv.name}", delimiter=",", names=True)  # time, {", ".join(inputs)}')
        w(f'r = simulate_fmu("build/{name}.fmu", stop_time={stop}, output_interval={h}, input=inp,')
    else:
        w(f'r = simulate_fmu("build/{name}.fmu", stop_time={stop}, output_interval={h},')
    w(f"                 output={outputs!r})")
    w("```\n")
    w("For co-simulation FMUs fmpy ignores `step_size`: `output_interval` is the communication step.")
    if inputs and in_csv.is_file() and ref_csv.is_file():
        w("fmpy applies the input row of the *start* of each step; the reference applies the row of its "
          "*end* (row 0 during initialization, as a Gauss-Seidel master feeds a downstream block), so a plain "
          "`simulate_fmu` with these inputs runs about one sample behind the reference (for a block without "
          "initialization effects, such as the Smoother, exactly: its output at t[k+1] is the reference's "
          "at t[k]). To reproduce the reference exactly, step it as the component test does:\n")
        w("```python")
        w("from auvnav.cosim import references")
        w("from auvnav.cosim.drive import drive_fmu")
        w(f'inputs = references.read_csv("fmus/{name}/{in_csv.name}"); inputs.pop("time")')
        w(f'got = drive_fmu("build/{name}.fmu", inputs, step={h})   # == {ref_csv.name} to 1e-12')
        w("```\n")
    elif ref_csv.is_file():
        w(f"Without inputs the call above reproduces `{ref_csv.name}`.\n")
    else:
        w("")
    w("## Recorded inputs and reference outputs\n")
    if in_csv.is_file():
        w(f"- [`{in_csv.name}`]({in_csv.name}): the inputs this block sees in the first two scans (18 s) of the "
          "pool scenario, recorded from the in-process chain (`auvnav.pipeline.NavigationChain`).")
    if ref_csv.is_file():
        w(f"- [`{ref_csv.name}`]({ref_csv.name}): the reference outputs; `tests/test_components.py` drives the "
          "built FMU through fmpy with the inputs and requires every output to match to 1e-12.")
    if not in_csv.is_file() and not ref_csv.is_file():
        w(f"- none yet: `{in_csv.name}` / `{ref_csv.name}` are missing.")
    w("\nRegenerate the recordings with `python -m auvnav.cosim.references` (only after an intended change of "
      "an algorithm), then this readme with `python -m auvnav.cosim.fmudocs`.\n")
    return "\n".join(out)


def _script_name(folder: Path) -> str:
    scripts = sorted(folder.glob("auvnav_*.py"))
    return scripts[0].name if scripts else "?"


def write_readme(name: str, fmu_path: Path, folder: Path, plot: bool = True) -> list[Path]:
    """Write ``folder/README.md`` (and the reference plot); returns the files written."""
    written = []
    ref_csv = folder / f"{name}_ref.csv"
    if plot and ref_csv.is_file():
        p = plot_reference(name, ref_csv, folder / f"{name}_ref.png")
        if p:
            written.append(p)
    text = render_readme(name, fmu_path, folder)
    readme = folder / "README.md"
    readme.write_text(text, encoding="utf-8")
    written.append(readme)
    return written


def generate(build_dir=DEFAULT_BUILD_DIR, names=None, *, fmus_dir=None, core_dir=None,
             plot: bool = True) -> list[Path]:
    """(Re)build what is stale with ensure_fmus, then write every FMU folder's readme and plot."""
    from .build import ensure_fmus

    fmus = ensure_fmus(build_dir, fmus_dir=fmus_dir, core_dir=core_dir)
    folders = model_folders(fmus_dir)
    written: list[Path] = []
    for name, folder in folders.items():
        if names and name not in names:
            continue
        written += write_readme(name, fmus[name], folder, plot=plot)
    return written


def check_readme(name: str, fmu_path: Path, folder: Path) -> list[str]:
    """What is stale in ``folder/README.md`` against the built FMU: missing readme, equations
    block, plot, or variables of the FMU missing from (or described differently in) the table."""
    from fmpy import read_model_description

    readme = folder / "README.md"
    if not readme.is_file():
        return [f"{readme}: missing"]
    text = readme.read_text(encoding="utf-8")
    problems = []
    if _existing_equations(readme) is None or not _existing_equations(readme).strip():
        problems.append(f"{readme}: no equations block between {BEGIN} and {END}")
    if (folder / f"{name}_ref.csv").is_file() and not (folder / f"{name}_ref.png").is_file():
        problems.append(f"{folder / (name + '_ref.png')}: missing")
    table = {}
    for line in text.splitlines():
        m = re.match(r"\| `([^`]+)` \| (\w+) \| (\w+) \| ([^|]*) \|", line)
        if m:
            table[m.group(1)] = (m.group(2), m.group(3), m.group(4).strip())
    md = read_model_description(str(fmu_path))
    for r in _variables(md):
        got = table.get(r["name"])
        if got is None:
            problems.append(f"{readme}: variable {r['name']!r} of {fmu_path.name} is not in the table")
        elif got != (r["causality"], r["type"], r["unit"]):
            problems.append(f"{readme}: variable {r['name']!r} is listed as {got}, the FMU has "
                            f"{(r['causality'], r['type'], r['unit'])}")
    names = {v.name for v in md.modelVariables}
    for extra in sorted(set(table) - names):
        problems.append(f"{readme}: lists {extra!r}, which {fmu_path.name} does not have")
    return problems


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m auvnav.cosim.fmudocs", description=__doc__.split("\n\n")[0])
    p.add_argument("models", nargs="*", help="only these FMU folders (default: all)")
    p.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR), help="where the FMUs are built (default: build/)")
    p.add_argument("--no-plot", action="store_true", help="keep the existing plots")
    args = p.parse_args(argv)
    for path in generate(args.build_dir, args.models or None, plot=not args.no_plot):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    from .hardexit import hard_exit

    hard_exit(main())
