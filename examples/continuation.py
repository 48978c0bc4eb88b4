"""Continuation of the single valve: its Hopf curve in (damping, Q_in) beside Eq. 35.

The initial model (Table 1, psi = 10 /mm) is traced in the damping b at Q_in = 15 SLPM; its Hopf
point starts the Hopf curve in (b, Q_in), which the paper gives in closed form as the minimum
stabilising damping b_min(Q_in) of Eq. 35. Prints the Hopf point, where the curve ends, and the
curve beside Eq. 35 at a few inflows.
Run: python3 examples/continuation.py
"""

from analog.analysis.continuation.run import continue_single_valve
from analog.analysis.stability import min_damping_at
from analog.model.params import ValveSystem, preset

valve = preset("initial", psi_per_mm=10.0)
run = continue_single_valve(ValveSystem(valve, 15.0), "damping", 1.0, 1e5, param2="q_in_slpm", lo2=2.0, hi2=30.0)

(hopf,) = run.special("H")
print(f"Hopf point at Q_in = 15 SLPM: b = {hopf['damping']:.3f} N s/mm, l1 = {hopf['l1']:.3e} ({hopf['kind']})")
(curve,) = [b for b in run.branches if b.kind == "hopf"]
for bt in sorted(curve.special, key=lambda s: -s["q_in_slpm"]):
    print(f"{bt['type']} at Q_in = {bt['q_in_slpm']:.4f} SLPM, b = {bt['damping']:.2f} N s/mm")
regulation = sorted((p for p in curve.points if not p["neutral_saddle"] and p["state"]["x(valve)"] < 2.0),
                    key=lambda p: p["q_in_slpm"])
for p in regulation[::len(regulation) // 4]:
    eq35 = min_damping_at(ValveSystem(valve, p["q_in_slpm"]), p["state"]["x(valve)"])
    print(f"Q_in = {p['q_in_slpm']:6.3f} SLPM: Hopf curve b = {p['damping']:9.3f}, Eq. 35 b_min = {eq35:9.3f} N s/mm")
worst = max(abs(p["damping"] / min_damping_at(ValveSystem(valve, p["q_in_slpm"]), p["state"]["x(valve)"]) - 1)
            for p in regulation)
print(f"{len(regulation)} points of the Hopf curve on the regulation branch: largest relative difference "
      f"from Eq. 35 {worst:.1e}")
