"""``derive bench``'s outputs: the table on stdout, the robot's section of
BENCHMARKS.md (replaced when run again) and the two PNG bar charts."""
from __future__ import annotations

import re
from pathlib import Path

from .results import POOL, Results, short_ops

def _fmt(ns: float) -> str:
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e4:
        return f"{ns / 1e3:.1f} µs"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.1f} ns"


def table_rows(res: Results):
    rows = []
    for kind, forms in (("fk", res.fk_forms), ("ik", res.ik_forms)):
        for f in forms:
            k = (kind, f)
            rows.append([f"{kind}_{f}", short_ops(res.ops_c.get(k, "?")),
                         _fmt(res.c[k].median) if k in res.c else "–",
                         _fmt(res.np_single[k].median), _fmt(res.np_batch[k].median)])
    k = ("ik", "opw_baseline")
    if k in res.c:
        rows.append(["ik, OPW baseline (hand-written C)", "not counted", _fmt(res.c[k].median),
                     "–", "–"])
    return rows


HEADERS = ["function", "ops (C, from the `ops:` line)", "C, per call",
           "NumPy, one call", "NumPy, per pose in a batch"]


def markdown_table(res: Results) -> str:
    hdr = list(HEADERS)
    hdr[-1] = f"NumPy, per pose in a batch of {res.batch}"
    lines = ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for r in table_rows(res):
        lines.append("| " + " | ".join(r) + " |")
    return "\n".join(lines)


def text_table(res: Results) -> str:
    rows = [HEADERS] + table_rows(res)
    w = [max(len(r[i]) for r in rows) for i in range(len(HEADERS))]
    out = []
    for j, r in enumerate(rows):
        out.append("  ".join(c.ljust(w[i]) if i < 2 else c.rjust(w[i]) for i, c in enumerate(r)))
        if j == 0:
            out.append("  ".join("-" * x for x in w))
    return "\n".join(out)


def opw_lines(res: Results):
    return [f"{k}: {_fmt(t.median)}" + (" per pose" if "batch" in t.extra else " per call")
            for k, t in res.opw.items()]


def opw_cpp_lines(name: str, o) -> list:
    """The opw_kinematics C++ comparison (an opw_cpp.OpwCpp of robot ``name``) as
    Markdown lines."""
    c = o.check
    t = {k: (o.median(k), min(v), max(v)) for k, v in o.times.items()}
    w = {k: sorted(v)[len(v) // 2] for k, v in o.wall.items()}
    L = [f"opw_kinematics (C++, Eigen {o.eigen}; headers from `{o.include}`) against `{name}_ik` "
         f"(the scalar C IK, `poe`), each call a real call: four translation units, "
         f"`{' '.join(o.c_flags)}` for `{name}.c` (and again with `{' '.join(o.vector_flags)}`, "
         f"its functions renamed, for the lane kernel), `{' '.join(o.cxx_flags)}` for the opw wrapper "
         f"and the driver; {len(o.times['derive'])} repetitions of ~"
         f"{o.target_ms:g} ms each in turn in one process, the order swapped every repetition; "
         "time is this thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`: the machine is shared), "
         "wall-clock medians beside it.",
         "",
         f"Checked first on the {c['poses']} pool poses: opw's `forward` against the generated FK "
         f"to {c['fk_err']:.2g}; {c['exact']} exact solutions of ours, {c['opw_finite']} finite of "
         f"opw's ({c['opw_good']} meet their pose to 1e-9); {c['ours_in_opw']} of ours among opw's, "
         f"{c['opw_in_ours']} of opw's among ours (modulo 2π, 1e-7 rad); the same solution set "
         f"for {c['same_sets']} poses; the generating q among ours for {c['gen_ours']}, among "
         f"opw's for {c['gen_opw']}." + ("" if o.correct() else
                                         " **The sets differ: the times below compare unlike work.**"),
         "",
         "| IK, all solutions | median (CPU) | min – max (CPU) | median (wall) |",
         "|---|---|---|---|"]
    big = c.get("big", POOL)
    for k, label in (("derive", f"`{name}_ik`, per call"), ("opw", "`opw_kinematics::inverse`, per call"),
                     ("batch", f"`{name}_ik_batch` on {big} poses, per pose (the loop over `{name}_ik`)"),
                     ("lanes", f"`{name}_ik_batch` built with `{' '.join(o.vector_flags)}`, on the same "
                               f"{big} poses, per pose (the lane kernel)")):
        if k in t:
            L.append(f"| {label} | {_fmt(t[k][0])} | {_fmt(t[k][1])} – {_fmt(t[k][2])} | {_fmt(w[k])} |")
    L += ["", f"- `{name}_ik` / opw_kinematics: **{o.ratio:.2f}** (median over the repetitions of the "
          f"ratio within one; ratio of the medians {t['derive'][0] / t['opw'][0]:.2f})"]
    if "lanes" in t:
        L.append(f"- the lane kernel / the loop over `{name}_ik`: {o.ratio_of('lanes', 'batch'):.2f} "
                 f"(median of the ratio within one repetition); its solutions, flags and counts "
                 f"differ from `{name}_ik`'s for {c['lanes_differ']} of the {big} poses (bit for bit)")
    return L


def opw_cpp_section(robot: str, o, note: str, machine: dict, date: str, command: str,
                    cxx: str) -> str:
    """The BENCHMARKS.md section of the opw_kinematics comparison (its own, so
    that ``derive bench ROBOT --opw-only`` replaces it alone)."""
    m = machine
    L = [f"<!-- derive bench opw_kinematics {robot}: begin -->",
         f"## {robot}: the C IK against opw_kinematics (C++)", "",
         f"- date: {date}", f"- command: `{command}`", f"- machine: `{m['uname']}`",
         f"- CPU: {m['cpu']} ({m['ncpu']} logical CPUs)", f"- compilers: {m['cc']}; {cxx}",
         f"- load average at the end {m.get('load', '?')} (1, 5, 15 min)", ""]
    L += opw_cpp_lines(robot, o) if o is not None else [f"- {note}"]
    L += ["", f"<!-- derive bench opw_kinematics {robot}: end -->"]
    return "\n".join(L) + "\n"


def section(res: Results, png_names=()) -> str:
    m = res.machine
    L = [f"<!-- derive bench {res.robot}: begin -->",
         f"## {res.robot}" + (" (quick run: fewer repetitions, smaller batch)" if res.quick else ""),
         "",
         f"- date: {res.date}",
         f"- command: `{res.command}`",
         f"- machine: `{m['uname']}`",
         f"- CPU: {m['cpu']} ({m['ncpu']} logical CPUs)",
         f"- compiler: {m['cc']}; flags `{m['cflags']}` (driver and solver in separate "
         "translation units: every call is a real call)",
         f"- Python {m['python']}, NumPy {m['numpy']}; load average at the end "
         f"{m.get('load', '?')} (1, 5, 15 min)",
         "",
         f"Medians over repeated runs ({res.reps_c} in C, {res.reps_single} for one NumPy "
         f"call, {res.reps_batch} for a NumPy batch). C: ns per call, each repetition a loop "
         f"of calls lasting ~{res.target_ms:g} ms over a pool of {POOL} seeded random joint "
         "vectors in [-3, 3] rad (IK: their FK poses). NumPy, one call: `fk(q)` / `ik(pose)` "
         "on a single `(6,)` / `(7,)` input, Python call overhead included. NumPy, batch: one "
         f"call on {res.batch} inputs, divided by {res.batch}. Solutions found by the C IK "
         f"on the {POOL} pool poses: " +
         (", ".join(f"{f} {v[0]}" for f, v in res.solutions_c.items() if f != "opw_baseline")
          or "–") + ".",
         "",
         markdown_table(res),
         "",
         *([f"The OPW baseline is `benchmarks/opw_baseline.c`, the closed form of "
            "Brandstötter, Angerer and Hofbaur (2014) written by hand in C99 from the paper "
            "(8 solutions per call, no validity flags), compiled with the same flags; "
            f"{res.solutions_c['opw_baseline'][0]} of its {8 * POOL} solutions on the pool "
            "meet their pose to 1e-9 by the generated FK.", ""]
           if "opw_baseline" in res.solutions_c else []),
         "The seed timed its Matlab 7 implementations on an Intel Core 2 Duo 2.2 GHz "
         "(its table 6.4); these are the generated solvers on the machine above.",
         ""]
    if res.opw:
        L += ["Reference: `py_opw_kinematics` (Rust `rs-opw-kinematics` behind a Python "
              "binding; the time includes the binding and its scipy `RigidTransform` "
              "conversion; `batch_inverse` returns one solution per pose, not all eight):",
              ""]
        L += [f"- {x}" for x in opw_lines(res)]
        L.append("")
    if res.opw_cpp is not None or res.opw_cpp_note:
        L += [f"opw_kinematics (C++): the section `{res.robot}: the C IK against opw_kinematics "
              "(C++)`, from the same run.", ""]
    for n in res.notes:
        L += [f"- {n}", ""]
    if png_names:
        L += ["Charts (the seed's figures 6.5 and 6.6): " +
              ", ".join(f"[{Path(p).name}]({p})" for p in png_names), ""]
    L.append(f"<!-- derive bench {res.robot}: end -->")
    return "\n".join(L) + "\n"


BENCH_HEADER = ("# Benchmarks\n\n"
                "Written by `derive bench ROBOT` (see `derive/commands/bench/`); each robot's section "
                "is replaced when the command is run again. Operation counts are the `ops:` "
                "lines of the emitted C functions.\n\n")


def update_markdown(path, res: Results, png_names=()) -> Path:
    return replace_section(path, res.robot, section(res, png_names))


def replace_section(path, key: str, new: str) -> Path:
    """Write ``new`` in place of the section ``key`` of the Markdown file (appended
    when it has none)."""
    path = Path(path)
    text = path.read_text() if path.exists() else BENCH_HEADER
    pat = re.compile(rf"<!-- derive bench {re.escape(key)}: begin -->.*?"
                     rf"<!-- derive bench {re.escape(key)}: end -->\n?", re.DOTALL)
    if pat.search(text):
        text = pat.sub(lambda _m: new, text, count=1)
    else:
        if not text.endswith("\n\n"):
            text = text.rstrip("\n") + "\n\n"
        text += new
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def charts(res: Results, out_dir) -> list:
    """PNG bar charts: FK times per formulation (figure 6.5) and IK times
    (figure 6.6), one panel per implementation."""
    from ..arm3d import pyplot
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, forms, fig_no in (("fk", res.fk_forms, "6.5"), ("ik", res.ik_forms, "6.6")):
        if not forms:
            continue
        panels = [("C (-O2), ns per call", {f: res.c[(kind, f)].median for f in forms if (kind, f) in res.c}),
                  ("NumPy, one call, µs", {f: res.np_single[(kind, f)].median / 1e3 for f in forms}),
                  (f"NumPy, batch of {res.batch}, ns per pose",
                   {f: res.np_batch[(kind, f)].median for f in forms})]
        ref = {}
        if kind == "ik" and ("ik", "opw_baseline") in res.c:
            ref[0] = ("OPW baseline\n(hand-written C)", res.c[("ik", "opw_baseline")].median)
        if kind == "ik" and res.opw:
            for k, t in res.opw.items():
                if "batch" in t.extra:
                    ref[2] = ("opw (Rust)\n1 sol./pose", t.median)
                else:
                    ref[1] = ("opw (Rust)\nall sol.", t.median / 1e3)
        fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4))
        for i, (ax, (title, vals)) in enumerate(zip(axes, panels)):
            labels = [f"{f}\n{short_ops(res.ops_c.get((kind, f), '?'), ('mul', 'add'))}\n"
                      f"{short_ops(res.ops_c.get((kind, f), '?'), ('div', 'sqrt', 'trig'))}"
                      if i == 0 else f for f in vals]
            heights = [vals[f] for f in vals]
            colors = [f"C{forms.index(f)}" for f in vals]
            if i in ref:
                labels.append(ref[i][0])
                heights.append(ref[i][1])
                colors.append("0.6")
            bars = ax.bar(range(len(labels)), heights, color=colors)
            ax.set_xticks(range(len(labels)))
            ax.set_xticklabels(labels, fontsize=6.5)
            ax.set_title(title, fontsize=10)
            for b, h in zip(bars, heights):
                ax.annotate(f"{h:.0f}" if h >= 100 else f"{h:.3g}", (b.get_x() + b.get_width() / 2, h), ha="center",
                            va="bottom", fontsize=8)
            ax.set_ylim(0, max(heights) * 1.18 if heights else 1)
        what = "forward" if kind == "fk" else "inverse"
        fig.suptitle(f"{res.robot}: {what} kinematics times by formulation (cf. the seed's "
                     f"figure {fig_no}), medians; under the C bars the ops of each C function "
                     "(mul add / div sqrt trig)",
                     fontsize=9)
        fig.tight_layout()
        p = out_dir / f"{res.robot}_{kind}_times.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
