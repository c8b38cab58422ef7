import numpy as np, math, sys
from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop
from rehabkit.trajectories.therapy import Movement, TherapyProgramme
from rehabkit.control.admittance import InteractionSettings
from rehabkit.patient import load_patient
g = load_ankle("prototype")
prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(15), math.radians(10)),), repetitions=4, rate=6.0)
mode, M, B = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
pat = sys.argv[4] if len(sys.argv)>4 else "normal"
r = run_closed_loop(g, 1, prog.reference(), ClosedLoopOptions(patient=load_patient(pat), interaction=InteractionSettings(mode, inertia=M, damping=B)), cycle=prog.cycle())
rec=r.record
print(mode, M, B, r.stop_reason.label, r.stop_time, "dur", len(rec["psi_x"]))
e = rec["patient_x_estimated"]-rec["patient_x"]
print(" est err rms %.2f peak true %.2f | psi range %.1f..%.1f cmd-ref max %.2f deg, assist max %.2f" % (np.sqrt(np.mean(e**2)), np.abs(rec["patient_x"]).max(), np.degrees(rec["psi_x"].min()), np.degrees(rec["psi_x"].max()), np.degrees(np.abs(rec["psi_x_commanded"]-rec["psi_x_ref"]).max()), np.abs(rec["assistance_x"]).max()))
