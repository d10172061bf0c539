# The EMPS benchmark's rig (data/emps/README.md; A. Janot, M. Gautier, M. Brunot, "Data Set and Reference
# Models of EMPS", 2019): a DC motor and ball screw moving a load in translation, in the benchmark's own
# closed loop. docs/emps.md.
#
# UNITS. The axis is PRISMATIC; the bench models it as its rotary actuator with a unit radius (1 m) and
# gear ratio 1, so every "rad" below is a metre of travel, "rad/s" m/s, "N*m" a force in N, "kg*m^2" a
# mass in kg and "N*m*s/rad" N*s/m. The traces keep the bench's names (theta_*, omega_*, torques); read
# them in m, m/s, N.
#
# Values: the published IDIM-LS model of the benchmark (reproduced to every digit by
# `actuator-bench identify --data data/emps/DATA_EMPS.mat`): M = 95.1089 kg, Fv = 203.5034 N*s/m,
# Fc = 20.3935 N, offset = -3.1648 N; the recording's gains kp, kv and drive gain g_tau.
name: emps
description: EMPS benchmark rig - one rigid prismatic axis (unit-radius rotary model, m and N), IDIM-LS model, EMPS loop.
sim:
  duration: 24.841        # [s] the recording's 24 841 samples of 1 ms
  timestep: 0.0005        # [s] physics step
  control_period: 0.001   # [s] the dSPACE loop's 1 kHz
  integrator: implicitfast
  seed: 0
plant:
  load_inertia: 95.108899 # [kg] (kg*m^2 at unit radius) M minus reducer_inertia: the moving mass is M = 95.1089
  reducer_inertia: 1.0e-6 # [kg] MuJoCo needs a body inertia here; with the load rigidly attached it adds to M
  gear_ratio: 1           # [-] the motor encoder reads the axis position directly (qm is on the load side, in m)
  motors:
    count: 1
    rotor_inertia: 0.0    # [kg] the rotor is part of the identified M
    drive: torque         # ideal force source: the current-driven DC motor, force = g_tau*nu
    torque_limit: 351.5065188   # [N] = 10 V x g_tau 35.15065188 N/V: the +-10 V saturation of the command
  friction:
    model: tustin
    coulomb: 20.3935      # [N] Fc; the breakaway is a frictionloss constraint: the axis truly sticks while |f - offset| <= Fc
    stiction: 0.0         # [N] no breakaway above Coulomb in the identified model
    viscous: 203.5034     # [N*s/m] Fv
    stribeck: 0.0         # [s/m] (no Stribeck term: stiction is 0)
  backlash:
    enabled: false        # no play: the slack joint is removed, the load is fixed to the "reducer" (one rigid axis)
  offset: -3.1648         # [N] tau = M*q'' + Fv*q' + Fc*sign(q') + offset
sensors:
  # the motor encoder on the load side: steps of 5e-8 m (2*pi/125663706 at unit radius = 5.0000e-8 m)
  motor_encoder: {counts_per_rev: 125663706, noise_std: 0.0}
  load_encoder: {counts_per_rev: 125663706, noise_std: 0.0}   # none on the rig: the bench's copy of the motor encoder
  velocity_filter_hz: 0.0
reference:
  kind: table
  file: emps_reference.csv   # qg of DATA_EMPS.mat [m], one row per 1 ms (relative to this file)
controller:
  kind: emps
  emps:
    kp: 160.18            # [1/s] outer position-loop gain (the recording's)
    kv: 243.45            # [V*s/m] inner velocity-loop gain
    drive_gain: 35.15065188   # [N/V] g_tau: the controller's force command is g_tau*nu
    limit: 10.0           # [V] saturation of nu
    delay: 1              # [control periods] nu(k) is applied one sample later (the report's loop)
metrics:
  settle: 0.0             # [s]
