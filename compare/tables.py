"""The comparison's tables as plain text: the ``J_CE`` table and its reductions, the refined GA
rows, the sensitivity study (what ``biped reproduce`` and ``biped show`` print)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .reproduction import Comparison, RefinedComparison, Sensitivity


METHODS = ("ga", "collocation")
"""The two methods, as named in the results file."""


BASELINE_TEXT = {"ga_polynomial": "the GA's minimum-TC polynomial",
                 "constant_torque": "the cheapest walk of zero torque change"}
"""How the tables name a shared TC baseline."""


def height_name(height: float) -> str:
    """``0.1 -> "height_100mm"``."""
    return f"height_{round(height * 1000):d}mm"


def table_text(comparison: Comparison) -> str:
    """The J_CE table and the reductions as plain text."""
    lines = ["J_CE = ½∫(τ² + τ_f²) dt [N² m² s] (the paper's 'J'); J_TC [N² m²/s]",
             f"{'trajectory':<16} {'GA J_CE':>12} {'colloc J_CE':>16} "
             f"{'GA J_TC':>10} {'colloc J_TC':>12}"]
    for i, name in enumerate(comparison.names):
        flags = ["" if comparison.success[m][i] else " (failed)" for m in METHODS]
        lines.append(f"{name:<16} {comparison.energy['ga'][i]:12.5f}{flags[0]:<0} "
                     f"{comparison.energy['collocation'][i]:16.5f}{flags[1]:<0} "
                     f"{comparison.torque_change['ga'][i]:10.4g} "
                     f"{comparison.torque_change['collocation'][i]:12.4g}")
    lines.append("")
    lines.append(f"{'reduction of J_CE by min CE':<36} {'GA':>8} {'colloc':>8} {'paper':>8}")
    ga_r, co_r = comparison.reductions["ga"], comparison.reductions["collocation"]
    lines.append(f"{'vs minimum TC':<36} {100 * ga_r.vs_torque_change:7.1f}% "
                 f"{100 * co_r.vs_torque_change:7.1f}% "
                 f"{100 * comparison.paper_reduction_vs_torque_change:7.1f}%")
    lines.append(f"{'vs best constant height':<36} {100 * ga_r.vs_constant_height:7.1f}% "
                 f"{100 * co_r.vs_constant_height:7.1f}% "
                 f"{100 * comparison.paper_reduction_vs_constant_height:7.1f}%")
    if comparison.torque_change_baseline != "own":
        what = BASELINE_TEXT[comparison.torque_change_baseline]
        failed = "" if comparison.torque_change_baseline_success else " (FAILED)"
        lines.append(f"  (TC baseline of both: {what}, J_CE "
                     f"{comparison.torque_change_baseline_energy:.5f}{failed}; the free minimum "
                     f"TC is a family, docs/model.md §11)")
    paper_best = height_name(comparison.paper_best_height)
    lines.append(f"{'  best constant height':<36} {ga_r.best_height.removeprefix('height_'):>8} "
                 f"{co_r.best_height.removeprefix('height_'):>8} "
                 f"{paper_best.removeprefix('height_'):>8}")
    return "\n".join(lines)


def refined_text(refined: RefinedComparison) -> str:
    """The refined GA rows and their reductions as plain text."""
    lines = ["the GA's runs refined by gradient (ga.refine_genes: the local optimum of each run's "
             "free genes), J_CE:"]
    for name, value, success in zip(refined.names, refined.energy, refined.success):
        label = "minimum CE" if name == "energy" else name.replace("height_", "y = ")
        lines.append(f"  {label:<14} {value:.5f}{'' if success else ' (FAILED)'}")
    r = refined.reductions
    lines.append(f"  reduction by the refined min CE: {100 * r.vs_torque_change:.1f} % vs TC "
                 f"(J_CE {refined.torque_change_energy:.5f}), {100 * r.vs_constant_height:.1f} % "
                 f"vs the best refined constant height ({r.best_height.removeprefix('height_')})")
    return "\n".join(lines)


def sensitivity_text(study: Sensitivity) -> str:
    """The sensitivity table as plain text."""
    lines = [f"{'configuration':<46} {'vs TC GA':>9} {'colloc':>8} {'vs h GA':>9} {'colloc':>8} "
             f"{'best h GA':>12} {'colloc':>12}"]
    for i, label in enumerate(study.labels):
        lines.append(
            f"{label:<46} {100 * study.reduction_vs_torque_change['ga'][i]:8.1f}% "
            f"{100 * study.reduction_vs_torque_change['collocation'][i]:7.1f}% "
            f"{100 * study.reduction_vs_constant_height['ga'][i]:8.1f}% "
            f"{100 * study.reduction_vs_constant_height['collocation'][i]:7.1f}% "
            f"{study.best_height['ga'][i]:>12} {study.best_height['collocation'][i]:>12}")
    return "\n".join(lines)
