"""report.md: the metrics table and what the numbers say.

Rendered only from the (rounded) metrics document, so it is as deterministic
as metrics.json, and every sentence is computed from it: which case plays
which part in a comparison is found from the cases' controller, model,
sampling, switching law and gains, never from their names; models are named
by their ``[models]`` key and file; a sentence about the paper appears only
when the document says the scenario reproduces it (``report.paper``, dropped
when a parameter file was replaced on the command line).
"""

from __future__ import annotations

import numpy as np

PAPERS = {"yu2006": "Yu (2006)"}


# ------------------------------------------------------------------ formatting
def _mrad(x):
    return f"{x * 1e3:.4g}"


#: Error display unit per coordinate kind (both scaled by 1e3 from SI, see _mrad).
_ERROR_UNIT = {"angle": "mrad", "displacement": "mm"}


def _eunit(doc: dict) -> str:
    """The error unit of the document's independent coordinates: "mrad" for
    angles, "mm" for displacements, per coordinate ("mrad / mm") when they
    differ (``mechanism.q_kinds``, from the meta; absent = angles)."""
    kinds = doc.get("mechanism", {}).get("q_kinds") or ["angle"]
    units = [_ERROR_UNIT.get(k, "1e-3 SI") for k in kinds]
    return units[0] if len(set(units)) == 1 else " / ".join(units)


def _nm(x):
    return f"{x:.4g}"


def _g(x):
    return f"{x:.3g}"


def _r(x):
    # A ratio keeps its trailing zeros: "1.00 times", not "1 times".
    return f"{x:#.3g}".rstrip(".") if abs(x) < 1e5 else f"{x:.3g}"


def _pair(vals, fmt):
    # None inside: a statistic that overflowed (metrics.json writes it as null).
    return "-" if vals is None else " / ".join("overflow" if v is None else fmt(v) for v in vals)


def _vec(vals, fmt=lambda v: f"{v:g}"):
    return "(" + ", ".join(fmt(v) for v in vals) + ")"


def _ratio(a, b):
    return f"{a / b:.3g}" if b else "inf"


def _times(a: float, b: float) -> str:
    # An exact model (b = 0) leaves nothing for Ks to dominate.
    return f"{a / b:.3g}" if b > 0 else "infinitely many"


def _row(name, m):
    cells = [m.get("label", name), f"`{name}`", m["controller"], m["model"], m["control"], m["switching"] or "-",
             _pair(m["rms_error"], _mrad), _pair(m["max_error"], _mrad),
             _pair(m["rms_torque"], _nm), _pair(m["max_torque"], _nm),
             _pair(m["chattering"], _g),
             "yes" if m["complete"] else f"**no** (stopped at {m.get('stopped_at', 0):g} s)"]
    return "| " + " | ".join(cells) + " |"


# ------------------------------------------------------------------ roles
def _close(a, b) -> bool:
    return a is not None and b is not None and len(a) == len(b) and bool(
        np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=0.0))


def matched_to(ct: dict, smc: dict) -> bool:
    """Computed torque whose error dynamics match the sliding surface: Kp = P^2, Kv = 2 P."""
    P = np.asarray(smc["gains"]["P"], float)
    return _close(ct["gains"]["Kp"], P**2) and _close(ct["gains"]["Kv"], 2 * P)


def _find(cases: dict, **want):
    for name, m in cases.items():
        if all(m.get(k) == v for k, v in want.items()) and m["complete"]:
            return name, m
    return None, None


def _exact_models(doc: dict) -> set:
    """``[models]`` keys whose file has the plant's bytes (a controller that knows the plant)."""
    files = doc.get("parameter_files", {})
    plant = files.get("plant", {}).get("sha256")
    return {k for k, f in files.items() if plant and f.get("sha256") == plant}


def _model_name(doc: dict, key: str) -> str:
    files = doc.get("parameter_files", {})
    note = doc.get("report", {}).get("models", {}).get(key)
    file = files.get(key, {}).get("path", "").rsplit("/", 1)[-1] or None
    inside = ", ".join(x for x in (file, note) if x)
    return f"the `{key}` model" + (f" ({inside})" if inside else "")


def _slowest_pole(Kp, Kv) -> list[float]:
    """Per joint: decay rate [1/s] of the slowest root of s^2 + Kv s + Kp (the error's time scale)."""
    out = []
    for kp, kv in zip(Kp, Kv):
        roots = np.roots([1.0, kv, kp])
        out.append(float(min(-r.real for r in roots)))
    return out


def _compare(a, b, names) -> str:
    """How ``a`` (errors of one law) compares with ``b`` (another), joint by joint, in words."""
    parts = []
    for qa, qb, n in zip(a, b, names):
        if qa < qb:
            parts.append(f"{_ratio(qb, qa)}x smaller on {n}")
        elif qa > qb:
            parts.append(f"{_ratio(qa, qb)}x larger on {n}")
        else:
            parts.append(f"equal on {n}")
    return ", ".join(parts)


# ------------------------------------------------------------------ sections
def _three_way(doc: dict, names) -> list[str]:
    cases = doc["cases"]
    smc_n, smc = _find(cases, controller="sliding_mode", switching="sgn(s)", control="sampled")
    if smc is None:
        return []
    model = smc["model"]
    bl_n, bl = _find(cases, controller="sliding_mode", switching="sat(s/phi)", control="sampled", model=model)
    ct_cands = [(n, m) for n, m in cases.items() if m["controller"] == "computed_torque" and m["model"] == model
                and m["control"] == "sampled" and m["complete"]]
    mt_n, mt = next(((n, m) for n, m in ct_cands if matched_to(m, smc)), (None, None))
    ref_n, ref = next(((n, m) for n, m in ct_cands if not matched_to(m, smc)), (None, None))
    if mt is None:
        return []
    paper = PAPERS.get(doc.get("report", {}).get("paper"))
    P = smc["gains"]["P"]
    rows = [(mt_n, mt), (smc_n, smc)] + ([(bl_n, bl)] if bl else [])
    lines = [
        "## A like-for-like comparison",
        "",
        f"All three use {_model_name(doc, model)} and the same sampling. On the sliding surface "
        f"s = de + P e the error decays like exp(-P_i t) with P = {_vec(P)} 1/s. Computed torque with "
        f"Kp = P^2 = {_vec(mt['gains']['Kp'])} 1/s^2 and Kv = 2 P = {_vec(mt['gains']['Kv'])} 1/s has a double "
        "pole at -P_i and is the sliding-mode law with another feedback on s: since dde + 2 P de + P^2 e = "
        "ds + P s and dq = v + s, its torque is D^ dv + C^ v + G^ - (D^ P + C^) s, against - Ks sgn(s) or "
        "- Ks sat(s/phi). The rows differ only in how s is driven to zero.",
        "",
        f"| case | gains | rms e [{_eunit(doc)}] | max e [{_eunit(doc)}] | rms tau [N m] | max tau [N m] | chattering [N m/step] |",
        "|---|---|---|---|---|---|---|",
    ]
    for n, m in rows:
        gains = (f"Kp = {_vec(m['gains']['Kp'])}, Kv = {_vec(m['gains']['Kv'])}" if m["controller"] ==
                 "computed_torque" else f"P = {_vec(m['gains']['P'])}, Ks = {_vec(m['gains']['Ks'])}"
                 + (f", phi = {m['gains']['phi']:g}" if m["switching"] == "sat(s/phi)" else ""))
        lines.append(f"| {m['label']} (`{n}`) | {gains} | {_pair(m['rms_error'], _mrad)} | "
                     f"{_pair(m['max_error'], _mrad)} | {_pair(m['rms_torque'], _nm)} | "
                     f"{_pair(m['max_torque'], _nm)} | {_pair(m['chattering'], _g)} |")
    lines.append("")
    e_mt, e_smc = mt["rms_error"], smc["rms_error"]
    lines += [
        f"**sgn(s) against matched computed torque.** The sliding-mode errors are {_compare(e_smc, e_mt, names)}, "
        f"for {_pair([a / b for a, b in zip(smc['rms_torque'], mt['rms_torque'])], _r)} times the rms torque and "
        f"{_pair([a / b if b else float('inf') for a, b in zip(smc['chattering'], mt['chattering'])], _r)} times "
        "the chattering.",
        "",
    ]
    if bl:
        lines += [
            f"**sat(s/phi) against matched computed torque.** With the boundary layer phi = "
            f"{bl['gains']['phi']:g} rad/s the errors are {_compare(bl['rms_error'], e_mt, names)}, for "
            f"{_pair([a / b for a, b in zip(bl['rms_torque'], mt['rms_torque'])], _r)} times the rms torque and "
            f"{_pair([a / b if b else float('inf') for a, b in zip(bl['chattering'], mt['chattering'])], _r)} "
            "times the chattering. Inside the layer the switching term is a proportional feedback Ks/phi = "
            f"{_vec([k / bl['gains']['phi'] for k in bl['gains']['Ks']])} N m s/rad on s, added on top of the "
            "model: a stiffer loop, not a switching one.",
            "",
        ]
    if ref is not None:
        e_ref = ref["rms_error"]
        poles = _slowest_pole(ref["gains"]["Kp"], ref["gains"]["Kv"])
        who = f"{paper} compares" if paper else "The scenario also compares"
        lines += [
            f"**Where the headline factor comes from.** {who} sliding mode with computed torque at Kp = "
            f"{_vec(ref['gains']['Kp'])}, Kv = {_vec(ref['gains']['Kv'])} ({ref['label']}, `{ref_n}`), whose "
            f"slowest error pole decays at {_vec(poles, _g)} 1/s against the surface's {_vec(P)} 1/s. Its rms "
            f"errors are {_pair(e_ref, _mrad)} {_eunit(doc)}, {_pair([a / b for a, b in zip(e_ref, e_smc)], _g)} times "
            f"those of sgn(s) sliding mode. Of these factors, {_pair([a / b for a, b in zip(e_ref, e_mt)], _g)} "
            f"come from the faster error dynamics alone (matched computed torque) and "
            f"{_pair([a / b for a, b in zip(e_mt, e_smc)], _g)} from the sliding-mode term (a factor below 1 "
            "means the term makes that joint worse).",
            "",
        ]
    lines += _conclusion(e_mt, smc, bl, names, paper, ref['rms_error'] if ref else None)
    return lines


def _conclusion(e_mt, smc, bl, names, paper, e_ref=None) -> list[str]:
    better = [a < b for a, b in zip(smc["rms_error"], e_mt)]
    if all(better):
        sgn = "sgn(s) sliding mode still tracks better than matched computed torque on every coordinate"
    elif any(better):
        sgn = ("sgn(s) sliding mode tracks better than matched computed torque on "
               + ", ".join(n for n, b in zip(names, better) if b) + " but worse on "
               + ", ".join(n for n, b in zip(names, better) if not b))
    else:
        sgn = "sgn(s) sliding mode tracks worse than matched computed torque on every coordinate"
    text = f"**What this changes.** Compared like for like, {sgn}, while it switches the full Ks every sample"
    bl_better = bool(bl) and all(a < b for a, b in zip(bl["rms_error"], e_mt))
    if bl:
        torque = _pair([a / b for a, b in zip(smc["rms_torque"], bl["rms_torque"])], _g)
        text += (f" (rms torque {torque} times that of the boundary-layer law); the boundary-layer law "
                 + ("beats" if bl_better else "does not beat") + " matched computed torque on every coordinate.")
    else:
        text += "."
    if paper and e_ref is not None:
        gains = [r / m for r, m in zip(e_ref, e_mt)]
        term = [m / s for m, s in zip(e_mt, smc["rms_error"])]
        if all(g > t for g, t in zip(gains, term)):
            why = "rests mostly on the sliding-mode controller's faster error dynamics, not on its switching term"
        else:
            why = "holds even with the gains matched, on the coordinates where the switching term's factor is larger"
        text += (f" The conclusion of {paper} that the sliding-mode controller tracks much better than computed torque "
                 f"(Figs. 4-5) {why}")
        text += ("; the structure's real gain is the stiffer in-layer feedback of the saturated law, which the paper "
                 "does not use." if bl_better else ".")
    return [text, ""]


def _sgn_cost(doc: dict) -> list[str]:
    """The sgn law against the first computed-torque case on the same model that is not matched to it."""
    cases = doc["cases"]
    d = doc["discretisation"]
    smc_n, smc = _find(cases, controller="sliding_mode", switching="sgn(s)", control="sampled")
    if smc is None:
        return []
    ct = next((m for m in cases.values() if m["controller"] == "computed_torque" and m["model"] == smc["model"]
               and m["control"] == "sampled" and m["complete"] and not matched_to(m, smc)), None)
    if ct is None:
        return []
    ks = smc["gains"]["Ks"]
    rise = [a / b for a, b in zip(smc["rms_torque"], ct["rms_torque"])]
    return [
        f"**Cost of the switching term.** The sgn(s) law ({smc['label']}) switches the full Ks = {_vec(ks)} N m "
        f"at the sample rate: rms torque rises from {_pair(ct['rms_torque'], _nm)} N m ({ct['label']}) to "
        f"{_pair(smc['rms_torque'], _nm)} N m (x{_pair(rise, _g)}), "
        f"peak torque to {_pair(smc['max_torque'], _nm)} N m, and the torque changes by "
        f"{_pair(smc['chattering'], _g)} N m per {d['dt']:g} s sample on average (computed torque: "
        f"{_pair(ct['chattering'], lambda v: f'{v:.2g}')}): a square wave near the sampling frequency that an "
        "actuator would have to follow.",
        "",
    ]


def _condition_31(doc: dict) -> list[str]:
    c31 = doc.get("condition_31")
    if not c31:
        return []
    smc = doc["cases"].get(c31.get("case", ""), None)
    if smc is not None and not smc["complete"]:
        return []
    mx, ks, margin = c31["max_model_error_torque"], c31["Ks"], c31["Ks_minus_max_model_error"]
    eta = c31.get("eta")
    model = _model_name(doc, c31["model"])
    head = (f"**Is Ks large enough?** Theorem 1 asks Ks_i >= |D~ dv + C~ v + G~|_i + eta_i. On the desired path "
            f"(e = 0) the torque error of {model} peaks at {_pair(mx, _g)} N m ({c31['points']} points), against "
            f"Ks = {_vec(ks)} N m: a margin of {_pair(margin, _g)} N m, so ")
    if eta is None:
        tail = ("the gains " + ("cover" if min(margin) >= 0 else "do not cover") + " the model's error; the "
                "scenario gives no eta (controller.sliding_mode.eta), so the theorem's margin is not checked.")
    elif all(m >= e for m, e in zip(margin, eta)):
        tail = (f"the gains cover the model's error with room for eta = {_vec(eta)} N m: Ks is "
                f"{' / '.join(_times(k, x) for k, x in zip(ks, mx))} times the uncertainty it has to dominate, and "
                "with sgn(s) every N m of that excess is switched at the sample rate.")
    else:
        tail = (f"the gains cover the model's error plus eta = {_vec(eta)} N m only partly (the sampled loop may "
                "still track, but the theorem's guarantee does not apply).")
    return [head + tail, ""]


def _sweep(doc: dict) -> list[str]:
    sweep = doc.get("phi_sweep")
    if not sweep:
        return []
    study = doc.get("study", {})
    model = _model_name(doc, study["model"]) if "model" in study else "the study's model"
    lines = [
        f"**Boundary-layer sweep** (sampled sliding mode, {model}, whole horizon). Inside the layer the switching "
        "term is a gain Ks/phi on s; sampled at dt it is a stable discrete loop only when dt Ks_i (D^-1)_ii / phi "
        "< 2, so below a phi of that order the saturated law still jumps between +-Ks every sample just as sgn "
        "does, and above it the chattering vanishes while the error grows roughly in proportion to phi.",
        "",
        f"| phi [rad/s] | rms e [{_eunit(doc)}] | max e [{_eunit(doc)}] | rms tau [N m] | chattering [N m/step] | complete |",
        "|---|---|---|---|---|---|",
    ]
    for s in sweep:
        lines.append(
            f"| {s['phi']:g}{' (sgn)' if s['phi'] == 0 else ''} | {_pair(s['rms_error'], _mrad)} | "
            f"{_pair(s['max_error'], _mrad)} | {_pair(s['rms_torque'], _nm)} | "
            f"{_pair(s['chattering'], _g)} | {'yes' if s['complete'] else '**no**'} |")
    lines.append("")
    return lines


def _sampling_alone(doc: dict) -> list[str]:
    cases = doc["cases"]
    d = doc["discretisation"]
    for key in sorted(_exact_models(doc)):
        s_n, s = _find(cases, controller="computed_torque", model=key, control="sampled")
        c_n, c = _find(cases, controller="computed_torque", model=key, control="continuous")
        if s and c and s["gains"] == c["gains"]:
            return [
                f"**Sampling alone.** Computed torque with {_model_name(doc, key)}, which has the plant's bytes, is "
                "exact only in continuous time: with the law re-evaluated at every RK4 stage the rms errors are "
                f"{_pair(c['rms_error'], _g)} rad (RK4 truncation and round-off), while the {d['dt']:g} s "
                f"zero-order hold leaves {_pair(s['rms_error'], _g)} rad: the floor of computed torque with "
                "these gains at this rate.",
                "",
            ]
    return []


def _frozen(m: dict) -> bool:
    return all(g == 0 for g in m["gains"]["Gamma"])


def _twin(cases: dict, m: dict):
    """The frozen-estimate case (Gamma = 0) with the same model, geometry, sampling, P and KD, if any."""
    for n, o in cases.items():
        if (o["controller"] == "adaptive" and _frozen(o) and o["complete"] and o["model"] == m["model"]
                and o["control"] == m["control"] and o["adaptive"]["geometry"] == m["adaptive"]["geometry"]
                and _close(o["gains"]["P"], m["gains"]["P"]) and _close(o["gains"]["KD"], m["gains"]["KD"])):
            return n, o
    return None, None


def _first_last(m: dict):
    tenths = [w for w in m["adaptive"]["rms_error_by_tenth"] if w is not None]
    return (tenths[0], tenths[-1]) if tenths else (None, None)


def _adaptive(doc: dict, names) -> list[str]:
    cases = doc["cases"]
    ad = [(n, m) for n, m in cases.items() if m["controller"] == "adaptive" and "adaptive" in m]
    if not ad:
        return []
    learning = [(n, m) for n, m in ad if not _frozen(m) and m["complete"]]
    first = (learning or ad)[0][1]
    rec = first["adaptive"]
    lines = [
        "## Adaptive control (Slotine-Li)",
        "",
        "The law is tau = Y(q, dq, v, dv) theta_hat - KD s with theta_hat' = -Gamma Y^T s, where e = q - q_des, "
        "s = de + P e, v = dq_des - P e, dv = ddq_des - P de, and Y theta = D dv + C(q, dq) v + G with the "
        "Christoffel C, so that with V = s^T D s / 2 + theta~^T Gamma^-1 theta~ / 2 the closed loop has "
        "dV/dt = -s^T KD s <= 0 in continuous time. It adapts only the base parameters: it takes the lengths and "
        f"g from {_model_name(doc, rec['geometry'])} and starts theta_hat at the base parameters of "
        f"{_model_name(doc, first['model'])}. Sampled, theta_hat is updated once per sample by explicit Euler "
        "from that sample alone, as a digital controller would; continuous, it is integrated with the plant by "
        "the same RK4 stages. A case with theta_min and theta_max keeps its estimate in that box: each sampled "
        "update is clipped to it, and in continuous time a rate pushing a component out through its bound is "
        "zeroed, which keeps dV/dt <= -s^T KD s while the plant's theta is inside the box.",
        "",
        f"| case | gains | rms e [{_eunit(doc)}] | rms e, first / last tenth of the horizon [{_eunit(doc)}] | rms tau [N m] | "
        "max tau [N m] | chattering [N m/step] |",
        "|---|---|---|---|---|---|---|",
    ]
    for n, m in ad:
        a, b = _first_last(m)
        gains = (f"P = {_vec(m['gains']['P'])}, KD = {_vec(m['gains']['KD'])}, "
                 + ("Gamma = 0" if _frozen(m) else f"Gamma = {_vec(m['gains']['Gamma'])}")
                 + (", projected onto [theta_min, theta_max]" if m["gains"].get("theta_min") else ""))
        lines.append(f"| {m['label']} (`{n}`) | {gains} | {_pair(m['rms_error'], _mrad)} | "
                     f"{_pair(a, _mrad)} -> {_pair(b, _mrad)} | {_pair(m['rms_torque'], _nm)} | "
                     f"{_pair(m['max_torque'], _nm)} | {_pair(m['chattering'], _g)} |")
    lines.append("")
    for n, m in learning:
        tn, tw = _twin(cases, m)
        if tw is None:
            continue
        a, b = _first_last(m)
        ta, tb = _first_last(tw)
        lines += [
            f"**What adaptation adds** ({m['label']}). Against the same law and geometry with theta_hat frozen at "
            f"its start ({tw['label']}), the rms errors are {_compare(m['rms_error'], tw['rms_error'], names)} over "
            f"the whole horizon and {_compare(b, tb, names)} over its last tenth, at "
            f"{_pair([x / y for x, y in zip(m['rms_torque'], tw['rms_torque'])], _r)} times the rms torque.",
            "",
        ]
    smc_n, smc = _find(cases, controller="sliding_mode", switching="sat(s/phi)", control="sampled")
    if learning and smc is not None:
        n, m = learning[0]
        torque = [x / y for x, y in zip(m["rms_torque"], smc["rms_torque"])]
        chatter = [x / y if y else float("inf") for x, y in zip(m["chattering"], smc["chattering"])]
        lines += [
            f"**Against the fixed-model laws.** The rms errors of {m['label']} are "
            f"{_compare(m['rms_error'], smc['rms_error'], names)} than those of {smc['label']}, at "
            f"{_pair(torque, _r)} times its rms torque and {_pair(chatter, _r)} "
            "times its chattering. This is not like for like in what the controller is told: the adaptive law has "
            f"the geometry of {_model_name(doc, rec['geometry'])}, the fixed-model laws the lengths of their own "
            "model file as well as its inertial values.",
            "",
        ]
    lines += _estimate_table(doc, ad, learning)
    lines += _excitation_caveat(learning[0][1] if learning else first)
    return lines


def _estimate_table(doc: dict, ad, learning) -> list[str]:
    rec = (learning or ad)[0][1]["adaptive"]
    if "theta_hat0" not in rec:
        return []
    head = "| base parameter | plant | start | relative error at the start |" + "".join(
        f" relative error at the end, `{n}` |" for n, _ in learning)
    lines = ["**The estimate** (units of each base parameter; relative errors divided by the plant's value):", "",
             head, "|---" * (4 + len(learning)) + "|"]
    for i, name in enumerate(rec["theta_names"]):
        row = (f"| {name} | {rec['theta_true'][i]:.6g} | {rec['theta_hat0'][i]:.6g} | "
               f"{rec['relative_error_initial'][i]:+.3g} |")
        row += "".join(f" {m['adaptive']['relative_error_final'][i]:+.3g} |" for _, m in learning)
        lines.append(row)
    lines.append("")
    for n, m in learning:
        a = m["adaptive"]
        ratio = [mx / max(abs(x), abs(y)) for mx, x, y in zip(a["theta_hat_max_abs"], a["theta_hat0"], a["theta_true"])]
        worst = int(np.argmax(ratio))
        lines.append(f"In `{n}` every estimate stays bounded: the largest |theta_hat_i| reached is at most "
                     f"{max(ratio):.3g} times the larger of |start| and |plant| ({a['theta_names'][worst]}).")
    lines.append("")
    return lines


def _excitation_caveat(m: dict) -> list[str]:
    ex = m["adaptive"].get("excitation") or {}
    text = ("**Persistent excitation.** The Lyapunov argument drives s, and with it the tracking error, to zero "
            "whatever the path; it says nothing about theta_hat, which tends to the plant's theta only along the "
            "combinations of base parameters that the path excites persistently, and stays wherever the transient "
            "left it along the others.")
    lines = [text, ""]
    if "diagonal_rates" not in ex:
        return lines
    names = m["adaptive"]["theta_names"]
    dead = ex.get("not_excited") or []
    if dead:
        rel = dict(zip(names, m["adaptive"].get("relative_error_final", [None] * len(names))))
        lines += [
            f"On this path the regressor column of {', '.join(dead)} is zero at every point (Y at v = dq_des, "
            f"dv = ddq_des, {ex['points']} points): its estimate moves only while the tracking error is not zero, "
            "so it is not learned, and its final relative error ("
            + ", ".join(f"{d}: {rel[d]:+.3g}" if rel.get(d) is not None else d for d in dead)
            + ") says only where the transient left it; a path that accelerates that joint would teach it.",
            "",
        ]
    text = ("With s fast next to the adaptation, s ~ KD^-1 Y theta~, and on average theta~' ~ -Gamma W theta~ with "
            "W = mean(Y^T KD^-1 Y) over the desired path; the rates Gamma_i W_ii are "
            + ", ".join(f"{n} {r:.3g}" for n, r in zip(names, ex["diagonal_rates"]))
            + " 1/s, and the eigen-rates of Gamma^1/2 W Gamma^1/2 are "
            + ", ".join(f"{r:.3g}" for r in ex["eigen_rates"]) + " 1/s.")
    period = ex.get("path_period")
    if period:
        fast = [r for r in ex["eigen_rates"] if r > 1.0 / period]
        text += (f" The average describes the estimate only for rates well below 1 / T = {1.0 / period:.3g} 1/s, "
                 f"T = {period:.3g} s being the desired path's slowest period; ")
        if fast:
            text += (f"{len(fast)} of these are above it, so the path teaches one combination after another as it "
                     "passes through the configurations that excite it, and the estimate converges in steps "
                     "(fig7_theta_hat.png) rather than at these rates.")
        else:
            text += "all of these are below it, so they are the estimate's convergence rates, to first order."
    return lines + [text, ""]


def _mode_text(mode: int, doc: dict) -> str:
    """+1 / -1 for one dyad; a bit mask over the dyads is printed as such."""
    if doc["plant"].get("mode_encoding") == "bitmask":
        return f"{mode} (a bit mask over the dyads: bit j set puts dyad j on its -1 branch)"
    return f"{mode:+d}"


def render(doc: dict) -> str:
    d = doc["discretisation"]
    cases = doc["cases"]
    mech = doc.get("mechanism", {})
    names = mech.get("q") or ["q1", "q2"]  # documents written before the mechanism record were the five-bar's
    joints = " / ".join(names)
    files = doc.get("parameter_files", {})
    paper = PAPERS.get(doc.get("report", {}).get("paper"))
    lines = [
        f"# Closed-loop simulation: {doc['scenario']}",
        "",
    ]
    if paper:
        lines += [f"This scenario reproduces the simulation of {paper}, Section 4, and adds cases the paper does "
                  "not have.", ""]
    lines += [
        f"Mechanism `{mech.get('name', '?')}`; generated sources sha256 `{doc['library_sha256']}`; the plant is "
        f"{_model_name(doc, 'plant')}, assembly mode {_mode_text(doc['plant']['mode'], doc)}.",
        "",
    ]
    if files:
        lines += ["| model | file | sha256 |", "|---|---|---|"]
        lines += [f"| `{k}` | `{f['path']}`{' (--params)' if f.get('replaced_on_command_line') else ''} | "
                  f"`{f['sha256'][:16]}...` |" for k, f in files.items()]
        lines.append("")
    lines += [
        f"Discretisation: controller sampled every dt = {d['dt']:g} s with a zero-order hold "
        f"(`sampled`), or re-evaluated at every RK4 stage (`continuous`); plant integrated with "
        f"fixed-step RK4, {d['substeps']} step(s) per period; horizon {d['horizon']:g} s "
        f"({d['nsteps']} periods). Metrics are over every sample of the whole horizon; chattering is the "
        f"mean |tau[k+1] - tau[k]| per sample. Pairs are per coordinate ({joints}).",
        "",
        f"| case | name | controller | model | control | switching | rms e [{_eunit(doc)}] | max e [{_eunit(doc)}] "
        "| rms tau [N m] | max tau [N m] | chattering [N m/step] | complete |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_row(n, m) for n, m in cases.items()]
    lines.append("")
    if not doc["complete"]:
        lines += ["**Some cases stopped early** (see `fault` in metrics.json); their rows cover the partial "
                  "trajectory only.", ""]
    lines += _three_way(doc, names)
    extra = _sgn_cost(doc) + _condition_31(doc) + _sweep(doc) + _sampling_alone(doc)
    if extra:
        lines += ["## More on the sliding-mode law" if not paper else "## What the paper does not say", ""] + extra
    lines += _adaptive(doc, names)
    return "\n".join(lines)
