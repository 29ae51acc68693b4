"""Write an identification: identified.json, identified.toml, figures and report.md."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 110


def _json(ident, validation) -> dict:
    lib, est = ident.lib, ident.estimate
    nt = lib.ntheta
    friction = {}
    for k, name in enumerate(est.names[nt:]):
        friction[name] = {"value": float(est.value[nt + k]), "std": float(est.std[nt + k]),
                          "unit": "N m s/rad" if name.startswith("fv_") else "N m"}
    doc = {
        "mechanism": lib.prefix,
        "mode": ident.mode,
        "theta_names": list(lib.theta_names),
        "theta": est.value[:nt].tolist(),
        "theta_std": est.std[:nt].tolist(),
        "theta_expressions": [t["expr"] for t in lib.meta["theta"]],
        "friction": friction,
        "friction_model": f"tau_f = fv dq + fc tanh(dq / {ident.coulomb_eps:g} rad/s), per independent joint",
        "covariance": est.covariance.tolist(),
        "parameter_order": est.names,
        "condition_number": est.condition_number,
        "residual_rms": dict(zip(ident.measurements.tau_names, est.residual_rms.tolist())),
        # The residual's own spread, which holds model mismatch as well as noise.
        "residual_sigma": dict(zip(ident.measurements.tau_names, est.noise_sigma.tolist())),
        "measurement_noise": _noise(ident),
        "samples_used": est.samples_used,
        "samples_read": int(ident.measurements.t.size),
        "filter": ident.filtered.describe(),
        "data": ident.measurements.path,
        "notes": list(ident.measurements.notes),
        "realisation": "identified.toml" if ident.p_realised is not None else None,
        "realisation_error": ident.realisation_error,
    }
    if validation is not None:
        doc["validation"] = {k: v for k, v in validation.items() if k not in ("t", "measured", "predicted")}
    return doc


def _noise(ident) -> dict | None:
    v = ident.consistency
    if v is None:
        return None
    names = ident.measurements.tau_names
    return {"sigma": dict(zip(names, v.noise_sigma.tolist())),
            "in_filtered_residual": dict(zip(names, v.explained.tolist())),
            "residual_to_noise": dict(zip(names, v.ratio.tolist())), "limit": v.limit,
            "consistent": v.consistent, "cause": v.cause,
            "method": "third differences of the raw torques (median spread), through the identification's filter"}


def _toml(ident, geometry_path) -> str:
    lib = ident.lib
    lines = [f"# {lib.prefix}: one physical realisation of identified base parameters",
             f"# (python -m hmgen.ident.identify on {ident.measurements.path}; lengths and g from {geometry_path}).",
             "# Its base parameters equal theta-hat of identified.json; the split between masses,",
             "# offsets and inertias is the one closest to the geometry file's values, not measured.",
             "", f'mechanism = "{lib.prefix}"', ""]
    for spec, v in zip(lib.meta["parameters"], ident.p_realised):
        lines.append(f"{spec['name']} = {float(v)!r}  # {spec['unit']}")
    return "\n".join(lines) + "\n"


def _figure(path, t, measured, predicted, names, title):
    nq = measured.shape[1]
    fig, axes = plt.subplots(2, nq, figsize=(5.5 * nq, 6), sharex=True, squeeze=False)
    for j in range(nq):
        ax = axes[0, j]
        ax.plot(t, measured[:, j], ".", ms=2, label="measured (filtered)")
        ax.plot(t, predicted[:, j], "-", lw=0.8, label="identified model")
        ax.set_title(f"{names[j]}: {title}")
        ax.set_ylabel("torque [N m]")
        ax.legend(fontsize=7)
        ax = axes[1, j]
        ax.plot(t, measured[:, j] - predicted[:, j], ".", ms=2)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel("residual [N m]")
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def _report(doc, ident) -> str:
    lines = [f"# Identification of {doc['mechanism']}", "",
             f"Data: `{doc['data']}`, {doc['samples_read']} samples read, {doc['samples_used']} used "
             f"(filter: {doc['filter']['type']}, cut-off {doc['filter']['cutoff_hz']:.3g} Hz "
             f"{doc['filter']['cutoff_source']}, decimation {doc['filter']['decimation']}).", "",
             f"Condition number of the weighted, column-scaled regressor: {doc['condition_number']:.3g}.", "",
             "| parameter | estimate | std | rel. std | expression |", "|---|---|---|---|---|"]
    for n, v, s, e in zip(doc["theta_names"], doc["theta"], doc["theta_std"], doc["theta_expressions"]):
        lines.append(f"| {n} | {v:.6g} | {s:.3g} | {abs(s / v) if v else float('inf'):.2%} | `{e}` |")
    for n, f in doc["friction"].items():
        lines.append(f"| {n} | {f['value']:.6g} | {f['std']:.3g} | "
                     f"{abs(f['std'] / f['value']) if f['value'] else float('inf'):.2%} | {f['unit']} |")
    lines += ["", f"Friction model: {doc['friction_model']}.", "",
              "Residual RMS per joint (N m): " + ", ".join(f"{k} {v:.4g}" for k, v in doc["residual_rms"].items()), ""]
    noise = doc.get("measurement_noise")
    if noise:
        lines += ["Residual over what the measurement noise explains: "
                  + ", ".join(f"{k} {v:.3g}" for k, v in noise["residual_to_noise"].items())
                  + f" (limit {noise['limit']:.3g}).", ""]
        if not noise["consistent"]:
            lines += [f"**The model does not explain these data; the estimates are biased.** {noise['cause']}", ""]
    if doc.get("validation"):
        v = doc["validation"]
        lines += [f"Validation on `{v['file']}` ({v['samples_used']} samples): prediction RMS "
                  + ", ".join(f"{x:.4g}" for x in v["prediction_rms"]) + " N m, "
                  + ", ".join(f"{x:.2f}" for x in v["ratio_to_noise"]) + " x the identification noise level.", ""]
    if doc["realisation"]:
        lines += ["`identified.toml` is one physical parameter set with exactly these base parameters, "
                  "closest to the geometry file's inertial values; use it as any parameter file.", ""]
    else:
        lines += [f"No parameter file written: {doc['realisation_error']}", ""]
    if doc["notes"]:
        lines += ["Notes: " + "; ".join(doc["notes"]), ""]
    lines += ["![torques](torque_fit.png)", ""]
    if doc.get("validation"):
        lines += ["![validation](torque_validation.png)", ""]
    return "\n".join(lines)


def write(out: Path, ident, geometry_path, validation=None) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = _json(ident, validation)
    (out / "identified.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    toml = out / "identified.toml"
    if ident.p_realised is not None:
        toml.write_text(_toml(ident, geometry_path), encoding="utf-8")
    elif toml.exists():
        toml.unlink()  # a stale realisation from an earlier run must not pass for this one's
    est = ident.estimate
    _figure(out / "torque_fit.png", ident.t_used, est.measured, est.predicted, ident.measurements.tau_names,
            "identification data")
    if validation is not None:
        _figure(out / "torque_validation.png", validation["t"], validation["measured"], validation["predicted"],
                ident.measurements.tau_names, "validation data")
    (out / "report.md").write_text(_report(doc, ident), encoding="utf-8")
    return doc
