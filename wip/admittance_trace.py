import numpy as np, math, sys
from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop
from rehabkit.trajectories.therapy import Movement, TherapyProgramme
from rehabkit.control.admittance import InteractionSettings
from rehabkit.patient import load_patient
g = load_ankle("prototype")
prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(15), math.radians(10)),), repetitions=1, rate=6.0)
r = run_closed_loop(g, 1, prog.reference(), ClosedLoopOptions(patient=load_patient(sys.argv[2] if len(sys.argv)>2 else "normal"), interaction=InteractionSettings(sys.argv[1])), cycle=prog.cycle())
rec=r.record
print(r.stop_reason.label, r.stop_time)
for k in range(980,len(rec["q1"]),8):
    print(k, "v1 %.2f v2 %.2f u1 %.2f u2 %.2f L1 %.1f L2 %.1f psix %.3f cmdx %.3f estx %.2f truex %.2f psiy %.3f cmdy %.3f esty %.2f truey %.2f" % tuple([rec[c][k]*s for c,s in [("q1_dot",1e3),("q2_dot",1e3),("u1",1),("u2",1),("load_1",1),("load_2",1),("psi_x",57.3),("psi_x_commanded",57.3),("patient_x_estimated",1),("patient_x",1),("psi_y",57.3),("psi_y_commanded",57.3),("patient_y_estimated",1),("patient_y",1)]]))
