"""report.md: the metrics table and what the numbers say beyond the paper.

Rendered only from the (rounded) metrics document, so it is as deterministic
as metrics.json.
"""

from __future__ import annotations


def _mrad(x):
    return f"{x * 1e3:.4g}"


def _nm(x):
    return f"{x:.4g}"


def _pair(vals, fmt):
    return "-" if vals is None else " / ".join(fmt(v) for v in vals)


def _row(name, m):
    cells = [name, m["controller"], m["model"], m["control"], m["switching"] or "-",
             _pair(m["rms_error"], _mrad), _pair(m["max_error"], _mrad),
             _pair(m["rms_torque"], _nm), _pair(m["max_torque"], _nm),
             _pair(m["chattering"], lambda v: f"{v:.3g}"), "yes" if m["complete"] else "**no**"]
    return "| " + " | ".join(cells) + " |"


def _ratio(a, b):
    return f"{a / b:.3g}" if b else "inf"


def render(doc: dict) -> str:
    d = doc["discretisation"]
    cases = doc["cases"]
    lines = [
        f"# Closed-loop simulation: {doc['scenario']}",
        "",
        f"Generated sources sha256 `{doc['library_sha256']}`; plant `{doc['plant']['model_file']}`, "
        f"assembly mode {doc['plant']['mode']:+d}.",
        "",
        f"Discretisation: controller sampled every dt = {d['dt']:g} s with a zero-order hold "
        f"(`sampled`), or re-evaluated at every RK4 stage (`continuous`); plant integrated with "
        f"fixed-step RK4, {d['substeps']} step(s) per period; horizon {d['horizon']:g} s "
        f"({d['nsteps']} periods). Metrics are over every sample of the whole horizon; chattering is the "
        "mean |tau[k+1] - tau[k]| per sample.",
        "",
        "| case | controller | model | control | switching | rms e1 / e2 [mrad] | max e1 / e2 [mrad] "
        "| rms tau1 / tau2 [N m] | max tau1 / tau2 [N m] | chattering 1 / 2 [N m/step] | complete |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_row(n, m) for n, m in cases.items()]
    lines.append("")
    if not doc["complete"]:
        lines += ["**Some cases stopped early** (see `fault` in metrics.json); their rows cover the partial "
                  "trajectory only.", ""]

    g = cases.get
    ct_x, ct_e, smc, smb = g("ct_exact"), g("ct_estimated"), g("smc_estimated"), g("smc_estimated_boundary_layer")
    ct_xc = g("ct_exact_continuous")
    if ct_e and smc and smb and all(c["complete"] for c in (ct_e, smc, smb)):
        lines += ["## What the paper does not say", ""]
        lines += [
            "**Tracking.** With the Table 2 model, computed torque alone leaves rms errors of "
            f"{_mrad(ct_e['rms_error'][0])} / {_mrad(ct_e['rms_error'][1])} mrad (max "
            f"{_mrad(ct_e['max_error'][0])} / {_mrad(ct_e['max_error'][1])} mrad); adding the sliding-mode "
            f"term with sgn(s) brings them to {_mrad(smc['rms_error'][0])} / {_mrad(smc['rms_error'][1])} mrad "
            f"(factors {_ratio(ct_e['rms_error'][0], smc['rms_error'][0])} and "
            f"{_ratio(ct_e['rms_error'][1], smc['rms_error'][1])}), as the paper's Figs. 4-5 report "
            "qualitatively.",
            "",
            "**Cost of the sliding-mode gain.** The sgn(s) law switches the full Ks = "
            f"{smc['gains']['Ks'][0]:g} / {smc['gains']['Ks'][1]:g} N m at the sample rate: rms torque rises "
            f"from {_nm(ct_e['rms_torque'][0])} / {_nm(ct_e['rms_torque'][1])} N m (computed torque) to "
            f"{_nm(smc['rms_torque'][0])} / {_nm(smc['rms_torque'][1])} N m (x"
            f"{_ratio(smc['rms_torque'][0], ct_e['rms_torque'][0])} / x"
            f"{_ratio(smc['rms_torque'][1], ct_e['rms_torque'][1])}), peak torque to "
            f"{_nm(smc['max_torque'][0])} / {_nm(smc['max_torque'][1])} N m, and the torque changes by "
            f"{smc['chattering'][0]:.3g} / {smc['chattering'][1]:.3g} N m per {d['dt']:g} s sample on "
            f"average (computed torque: {ct_e['chattering'][0]:.2g} / {ct_e['chattering'][1]:.2g}), i.e. "
            f"x{_ratio(smc['chattering'][0], ct_e['chattering'][0])} / "
            f"x{_ratio(smc['chattering'][1], ct_e['chattering'][1])}: a square wave near the sampling "
            "frequency that an actuator would have to follow.",
            "",
            f"**Boundary layer phi = {smb['gains']['phi']:g} rad/s** (sat(s/phi), same gains, same sampling): "
            f"rms errors {_mrad(smb['rms_error'][0])} / {_mrad(smb['rms_error'][1])} mrad, rms torque "
            f"{_nm(smb['rms_torque'][0])} / {_nm(smb['rms_torque'][1])} N m, chattering "
            f"{smb['chattering'][0]:.3g} / {smb['chattering'][1]:.3g} N m per sample "
            f"(x{_ratio(smb['chattering'][0], smc['chattering'][0])} / "
            f"x{_ratio(smb['chattering'][1], smc['chattering'][1])} of the sgn law).",
            "",
        ]
    c31 = doc.get("condition_31")
    if c31 and smc and smc["complete"]:
        mx, ks = c31["max_model_error_torque"], c31["Ks"]
        lines += [
            "**Is Ks large enough?** Theorem 1 asks Ks_i >= |D~ dv + C~ v + G~|_i + eta_i. On the desired path "
            f"(e = 0) the {c31['model']} model's torque error peaks at {mx[0]:.3g} / {mx[1]:.3g} N m "
            f"({c31['points']} points), against Ks = {ks[0]:g} / {ks[1]:g} N m: a margin of "
            f"{c31['Ks_minus_max_model_error'][0]:.3g} / {c31['Ks_minus_max_model_error'][1]:.3g} N m, so "
            f"the gains cover the {c31['model']} model's error "
            + (f"with room for its eta = 0.4: Ks is {_times(ks[0], mx[0])} / {_times(ks[1], mx[1])} times the "
               "uncertainty it has to dominate, and with sgn(s) every N m of that excess is switched at the "
               "sample rate." if min(c31["Ks_minus_max_model_error"]) >= 0.4 else
               "only partly (the sampled loop still tracks, but the theorem's guarantee does not apply)."),
            "",
        ]
    sweep = doc.get("phi_sweep")
    if sweep:
        lines += [
            "**Boundary-layer sweep** (sampled sliding mode, estimated model, whole horizon). Inside the layer "
            "the switching term is a gain Ks/phi on s; sampled at dt it is a stable discrete loop only when "
            "dt Ks_i (D^-1)_ii / phi < 2, so below a phi of that order the saturated law still jumps between "
            "+-Ks every sample just as sgn does, and above it the chattering vanishes while the error grows "
            "roughly in proportion to phi.",
            "",
            "| phi [rad/s] | rms e1 / e2 [mrad] | max e1 / e2 [mrad] | rms tau1 / tau2 [N m] | "
            "chattering 1 / 2 [N m/step] | complete |",
            "|---|---|---|---|---|---|",
        ]
        for s in sweep:
            lines.append(
                f"| {s['phi']:g}{' (sgn)' if s['phi'] == 0 else ''} | {_pair(s['rms_error'], _mrad)} | "
                f"{_pair(s['max_error'], _mrad)} | {_pair(s['rms_torque'], _nm)} | "
                f"{_pair(s['chattering'], lambda v: f'{v:.3g}')} | {'yes' if s['complete'] else '**no**'} |")
        lines.append("")
    if ct_x and ct_xc and ct_x["complete"] and ct_xc["complete"]:
        lines += [
            "**Sampling alone.** Computed torque with the exact model is exact only in continuous time: "
            f"with the law re-evaluated at every RK4 stage the rms errors are {ct_xc['rms_error'][0]:.3g} / "
            f"{ct_xc['rms_error'][1]:.3g} rad (RK4 truncation and round-off), while the {d['dt']:g} s "
            f"zero-order hold leaves {ct_x['rms_error'][0]:.3g} / {ct_x['rms_error'][1]:.3g} rad: the floor of "
            "computed torque with these gains at this rate. The boundary-layer sliding-mode loop goes below it "
            "because inside the layer it adds a much stiffer feedback (Ks/phi on s) on top of the same model.",
            "",
        ]
    return "\n".join(lines)


def _times(a: float, b: float) -> str:
    # An exact model (b = 0) leaves nothing for Ks to dominate.
    return f"{a / b:.3g}" if b > 0 else "infinitely many"
