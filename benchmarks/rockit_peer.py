"""Peer benchmark: ``ocp.solve`` against rockit (``rockit-meco``) on the same collocation NLP.

Run: ``python benchmarks/rockit_peer.py [--runs 3]``. Needs rockit: ``pip install -e '.[bench]'``
(or ``pip install rockit-meco``). Every measurement runs in a fresh Python process (this script
with ``--worker``): a cold solve (the NLP built and solved, the friction-smoothing continuation
included), then in the same process a warm re-solve of the step length ``1.02 L`` from the
converged solution. The medians over ``--runs`` processes are printed.

The NLP, both sides: the paper's robot and step (``ocp.Problem.paper()``), states
``x, y, ẋ, ẏ, ẍ, ÿ``, the jerks as controls constant per interval, 40 equal intervals,
Gauss-Legendre collocation of degree 3; ``x(0) = −L/2``, ``x(T) = L/2``, ``ẋ(0) = ẋ(T)``,
``y(0) = y(T)`` (``ocp.collocation.BOUNDARY``; ``ẏ`` free as in the paper's problem); the
path constraints of ``ocp.model.imposed_constraints`` at the mesh nodes and the collocation
points (with a constant height ``y ≡ h``: ``y(0) = h``, ``ẏ(0) = ÿ(0) = 0``, ``y⃛ = 0``, and the
``y ≥ y_min`` rows left out, as ``ocp.collocation`` does); the cost by the collocation
quadrature; the initial guess ``ocp.solve``'s default walk; Ipopt's options
``ocp.collocation.DEFAULT_IPOPT`` (cold) and with ``WARM_START_IPOPT`` (warm). Rockit
evaluates the project's own model (``ocp.model.model(friction).point``), never its equations
written again. The step length and the friction smoothing ``ε`` are rockit parameters, so
neither the continuation nor the warm re-solve transcribes rockit's problem again (the warm
re-solve rebuilds only its Ipopt solver, below). Where the two differ in form, not in the
optimum: ours fixes the constant height's ``y(0), ẏ(0), ÿ(0), y⃛`` by variable bounds, rockit
(``casadi.Opti``) by constraint rows; ours scales a collocation equation by the interval's
length, rockit divides by it; the variables and rows are ordered differently.

Sides:

- ``ours``: ``ocp.solve(problem)`` as shipped (``DirectCollocation()``: 2 more constraint
  points inside each interval and the dense check with its repair), so not quite rockit's NLP;
- ``ours, same NLP``: ``DirectCollocation(constraint_points=0, dense_repair=0)``, the NLP
  rockit poses (rockit's ``DirectCollocation`` imposes path constraints only on its control
  grid and at the integrator roots);
- ``rockit``: ``rockit.DirectCollocation(N=40, M=1, degree=3, scheme="legendre")``, Ipopt via
  ``casadi.Opti`` with ``expand=True`` (the MX graph expanded to SX, as ours is).

Both sides run the continuation ``ε = 0.1, 0.01, 0.001 m/s`` cold (each stage started from the
last stage's solution) and one Ipopt solve at the final ``ε`` warm (primal and dual variables
of the converged solution, Ipopt's warm-start options). Rockit's warm re-solve rebuilds its
Ipopt solver for the warm-start options (``casadi.Opti`` has one solver per option set and
shares no derivative functions between two), which is included in its wall time. The second
table gives each side's solve time without any build: ours the wall time of each Ipopt call
(``Solution.stages``), rockit Ipopt's ``t_wall_total`` (``record_time``); both include the
NLP's function evaluations.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import subprocess
import sys
import time
from typing import Any

CASES = {
    "CE, y = 0.100 m": {"cost": "energy", "height": 0.100},
    "CE, y = 0.125 m": {"cost": "energy", "height": 0.125},
    "TC, free": {"cost": "torque_change"},
}
"""The compared problems: ``ocp.Problem.paper(**options)``."""

SIDES = ("ours", "ours, same NLP", "rockit")

WARM_FACTOR = 1.02
"""The warm re-solve's step length, in units of the paper's ``L``."""

INTERVALS, DEGREE = 40, 3


def _ours(case: str, same_nlp: bool) -> dict[str, Any]:
    import ocp
    problem = ocp.Problem.paper(**CASES[case])
    method = (ocp.DirectCollocation(constraint_points=0, dense_repair=0) if same_nlp
              else ocp.DirectCollocation())
    started = time.perf_counter()
    solution = ocp.solve(problem, method)
    cold = time.perf_counter() - started
    longer = problem.replace(step=problem.step.replace(length=WARM_FACTOR * problem.step.length))
    started = time.perf_counter()
    again = ocp.solve(longer, method, initial_guess=solution)
    warm = time.perf_counter() - started
    final = solution.stages[2]     # the final-eps stage of the continuation
    return {"cold_s": cold, "cold_ipopt_s": solution.solve_time,
            "final_ipopt_s": final.solve_time, "final_iterations": final.iterations,
            "cold_iterations": solution.iterations, "cold_J": solution.objective,
            "cold_success": bool(solution.success), "intervals": solution.intervals,
            "warm_s": warm, "warm_ipopt_s": again.solve_time,
            "warm_iterations": again.iterations, "warm_J": again.objective,
            "warm_success": bool(again.success), "warm_stages": len(again.stages),
            "warm_intervals": again.intervals}


def _rockit(case: str) -> dict[str, Any]:
    import casadi as ca
    import rockit

    import ocp
    from ocp.collocation import DEFAULT_IPOPT, WARM_START_IPOPT
    from ocp.model import CONSTRAINTS, imposed_constraints, model
    from ocp.parameters import ROBOT_PARAMETERS
    from ocp.solver import default_continuation

    problem = ocp.Problem.paper(**CASES[case])
    robot, step, height = problem.robot, problem.step, problem.height
    energy_weight, torque_change_weight, _ = problem.weights

    def options(warm: bool) -> dict[str, Any]:
        ipopt = {**DEFAULT_IPOPT, **(WARM_START_IPOPT if warm else {})}
        return {"expand": True, "print_time": False, "record_time": True,
                **{"ipopt." + key: value for key, value in ipopt.items()}}

    started = time.perf_counter()
    rocp = rockit.Ocp(T=step.duration)
    x, y, xd, yd, xdd, ydd = (rocp.state() for _ in range(6))
    xddd, yddd = rocp.control(), rocp.control()
    for state, rate in ((x, xd), (y, yd), (xd, xdd), (yd, ydd), (xdd, xddd), (ydd, yddd)):
        rocp.set_der(state, rate)
    length = rocp.parameter()
    smoothing = rocp.parameter()
    numbers = robot.vector()
    k = ROBOT_PARAMETERS.index("friction_smoothing")
    robot_vector = ca.vertcat(ca.DM(numbers[:k]), smoothing, ca.DM(numbers[k + 1:]))
    point = model(robot.friction, exact_sign=False).point
    out = point(state=ca.vertcat(x, y, xd, yd, xdd, ydd), jerk=ca.vertcat(xddd, yddd),
                robot=robot_vector)
    objective = 0
    if energy_weight:
        objective += energy_weight * rocp.integral(out["energy_rate"])
    if torque_change_weight:
        objective += torque_change_weight * rocp.integral(out["torque_change_rate"])
    rocp.add_objective(objective)
    rows = [name for name in imposed_constraints(robot)
            if not (name == "height" and height is not None and height >= robot.height_min)]
    path = out["constraints"][[CONSTRAINTS.index(name) for name in rows]]
    rocp.subject_to(path <= 0, grid="control")             # the mesh nodes, the end included
    rocp.subject_to(path <= 0, grid="integrator_roots")    # the collocation points
    rocp.subject_to(rocp.at_t0(x) == -length / 2)
    rocp.subject_to(rocp.at_tf(x) == length / 2)
    rocp.subject_to(rocp.at_t0(xd) == rocp.at_tf(xd))
    rocp.subject_to(rocp.at_t0(y) == rocp.at_tf(y))
    level = height if height is not None else 1.25 * robot.height_min
    if height is not None:
        rocp.subject_to(rocp.at_t0(y) == height)
        rocp.subject_to(rocp.at_t0(yd) == 0)
        rocp.subject_to(rocp.at_t0(ydd) == 0)
        rocp.subject_to(yddd == 0, include_last=False)
    # ocp.solve's default start: the uniform walk at a constant height, jerks zero
    rocp.set_initial(x, step.length * (rocp.t / step.duration - 0.5))
    rocp.set_initial(y, level)
    rocp.set_initial(xd, step.length / step.duration)
    for state in (yd, xdd, ydd):
        rocp.set_initial(state, 0)
    rocp.set_value(length, step.length)
    rocp.method(rockit.DirectCollocation(N=INTERVALS, M=1, degree=DEGREE, scheme="legendre"))
    rocp.solver("ipopt", options(warm=False))
    stats, solution = [], None
    for epsilon in default_continuation(robot):
        rocp.set_value(smoothing, epsilon)
        if solution is not None:
            opti = rocp._method.opti
            opti.set_initial(opti.x, solution.value(opti.x))
        solution = rocp.solve()
        stats.append(dict(rocp._method.opti.stats()))
    cold = time.perf_counter() - started
    opti = rocp._method.opti
    cold_J = float(solution.value(opti.f))
    cold_status = stats[-1]["return_status"]

    started = time.perf_counter()
    rocp.set_value(length, WARM_FACTOR * step.length)
    opti.set_initial(opti.x, solution.value(opti.x))
    opti.set_initial(opti.lam_g, solution.value(opti.lam_g))
    opti.solver("ipopt", options(warm=True))
    again = rocp.solve()
    warm = time.perf_counter() - started
    warm_stats = dict(opti.stats())
    return {"cold_s": cold, "cold_ipopt_s": sum(s["t_wall_total"] for s in stats),
            "final_ipopt_s": stats[-1]["t_wall_total"], "final_iterations": stats[-1]["iter_count"],
            "cold_iterations": sum(s["iter_count"] for s in stats), "cold_J": cold_J,
            "cold_success": cold_status == "Solve_Succeeded", "intervals": INTERVALS,
            "warm_s": warm, "warm_ipopt_s": warm_stats["t_wall_total"],
            "warm_iterations": warm_stats["iter_count"], "warm_J": float(again.value(opti.f)),
            "warm_success": warm_stats["return_status"] == "Solve_Succeeded", "warm_stages": 1,
            "warm_intervals": INTERVALS}


def worker(side: str, case: str) -> dict[str, Any]:
    """One measurement in this process: cold, then warm (see the module docstring)."""
    if side == "rockit":
        return _rockit(case)
    return _ours(case, same_nlp=side == "ours, same NLP")


def _median(results: list[dict], key: str) -> float:
    return statistics.median(float(r[key]) for r in results)


def _ratio(a: float, b: float) -> str:
    return f"{a / b:5.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="processes per side and case")
    parser.add_argument("--worker", nargs=2, metavar=("SIDE", "CASE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(*args.worker)))
        return
    if importlib.util.find_spec("rockit") is None:
        sys.exit("rockit is not installed: pip install -e '.[bench]' (or pip install rockit-meco)")
    results: dict[tuple[str, str], list[dict]] = {(c, s): [] for c in CASES for s in SIDES}
    for _ in range(args.runs):          # the sides interleaved, so that load drifts hit each
        for case in CASES:
            for side in SIDES:
                done = subprocess.run([sys.executable, __file__, "--worker", side, case],
                                      capture_output=True, text=True, check=True)
                results[case, side].append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"medians of {args.runs} fresh processes each; warm: L x {WARM_FACTOR}; "
          f"iterations and J: ours / rockit")
    header = (f"{'case':<16} {'ours':<15} {'cold ours':>9} {'rockit':>7} {'ratio':>5} "
              f"{'warm ours':>9} {'rockit':>7} {'ratio':>5} {'iters cold':>10} {'iters warm':>10} "
              f"{'J ours':>12} {'J rockit':>12} {'rel. dJ':>8}")
    print(header)
    for case in CASES:
        theirs = results[case, "rockit"]
        for side in SIDES[:2]:
            mine = results[case, side]
            cold, rcold = _median(mine, "cold_s"), _median(theirs, "cold_s")
            warm, rwarm = _median(mine, "warm_s"), _median(theirs, "warm_s")
            j, rj = mine[-1]["warm_J"], theirs[-1]["warm_J"]
            jc, rjc = mine[-1]["cold_J"], theirs[-1]["cold_J"]
            print(f"{case:<16} {side:<15} {cold:9.3f} {rcold:7.3f} {_ratio(cold, rcold)} "
                  f"{warm:9.3f} {rwarm:7.3f} {_ratio(warm, rwarm)} "
                  f"{_median(mine, 'cold_iterations'):4.0f} /{_median(theirs, 'cold_iterations'):4.0f} "
                  f"{_median(mine, 'warm_iterations'):4.0f} /{_median(theirs, 'warm_iterations'):4.0f} "
                  f"{jc:12.9g} {rjc:12.9g} {abs(jc - rjc) / abs(rjc):8.1e}")
            print(f"{'':<16} {'  warm J':<15} {'':>9} {'':>7} {'':>5} {'':>9} {'':>7} {'':>5} "
                  f"{'':>10} {'':>10} {j:12.9g} {rj:12.9g} {abs(j - rj) / abs(rj):8.1e}")
    print("\nIpopt solve time without any build, medians [s]: cold = the three stages, "
          "final = the final-eps stage of the cold continuation, warm = the one re-solve")
    print(f"{'case':<16} {'ours':<15} {'cold ours':>9} {'rockit':>7} {'ratio':>5} "
          f"{'final ours':>10} {'rockit':>7} {'ratio':>5} {'iters':>11} "
          f"{'warm ours':>9} {'rockit':>7} {'ratio':>5}")
    for case in CASES:
        theirs = results[case, "rockit"]
        for side in SIDES[:2]:
            mine = results[case, side]
            values = [(_median(mine, key), _median(theirs, key))
                      for key in ("cold_ipopt_s", "final_ipopt_s", "warm_ipopt_s")]
            (c, rc), (f, rf), (w, rw) = values
            print(f"{case:<16} {side:<15} {c:9.3f} {rc:7.3f} {_ratio(c, rc)} {f:10.3f} {rf:7.3f} "
                  f"{_ratio(f, rf)} {_median(mine, 'final_iterations'):4.0f} /"
                  f"{_median(theirs, 'final_iterations'):4.0f} {w:9.3f} {rw:7.3f} {_ratio(w, rw)}")
    flags = [(c, s, r) for (c, s), rs in results.items() for r in rs
             if not (r["cold_success"] and r["warm_success"]) or r["intervals"] != INTERVALS
             or r["warm_stages"] != 1]
    for case, side, r in flags:
        print(f"note: {case}, {side}: cold success {r['cold_success']}, warm success "
              f"{r['warm_success']}, intervals {r['intervals']} / {r['warm_intervals']}, "
              f"warm stages {r['warm_stages']}")


if __name__ == "__main__":
    main()
