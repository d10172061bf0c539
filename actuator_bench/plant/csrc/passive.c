/*
 * actuator-bench: native MuJoCo physics callbacks of the plant (built and installed by
 * actuator_bench/passive.py; C so that mujoco.batch can run them on its threads without the GIL).
 *
 * ab_passive (mjcb_passive): friction forces the model's joints and constraints do not carry, as
 *   passive generalized forces [N*m]:
 *   - the Stribeck part of eq (2), w = qvel[dof]:
 *       qfrc_passive[dof] += copysign(alpha1 * (1 - exp(-beta*|w|)), w)
 *     the law of actuator_bench.laws.stribeck_passive (the same operations in the same order; only
 *     libm's exp may differ from numpy's in the last bit). Models opt in with the custom numeric
 *     "actuator_bench_stribeck" = [dof, alpha1 (N*m), beta (s/rad)]; any other model is left alone.
 *   - the LuGre bristle force (Canudas de Wit et al. 1995), z = act[actuator_actadr[id]]:
 *       g = alpha0 + alpha1*exp(-min((w/ws)^2, 700)),  zdot = w - sigma0*|w|*z/g,
 *       qfrc_passive[dof] -= sigma0*z + sigma1*zdot
 *     the laws actuator_bench.laws.lugre_g and lugre_bristle_force (alpha2*w is the joint damper).
 *     Numeric "actuator_bench_lugre" = [dof, id, sigma0, sigma1, alpha0, alpha1, ws].
 *
 *   - the current limit of a voltage drive (a chopper), before MuJoCo computes the actuators: for each
 *     motor of the numeric "actuator_bench_chopper" = [first userdata slot u, count, then per motor
 *     (actuator id, current limit I' in MuJoCo's current units)] the terminal voltage is reduced so
 *     that the winding current at the end of this step stays within +-I'. MuJoCo's dcmotor advances
 *     its current exactly for the voltage V and the motor speed w held over the step,
 *         i_next = a*i + (1 - a)*(V - K*w)/R,  a = exp(-timestep/te)  (te = L/R; a = 0 without L),
 *     so V is clipped to [K*w + R*(-I' - a*i)/(1 - a), K*w + R*(I' - a*i)/(1 - a)], then to the
 *     actuator's ctrlrange (the supply), with R the winding's resistance at its temperature
 *     (thermal model: R*(1 + tc*(T + T_ambient - T_ref)), as MuJoCo computes it). The command stays
 *     the caller's: userdata[u + 4j] keeps motor j's command, [u + 4j + 1] the voltage written
 *     into ctrl, [u + 4j + 2] = 1 while ctrl holds that voltage (the sensor callback puts the command
 *     back into ctrl after the step and clears it; a forward pass without sensors, as RK4's
 *     intermediate stages, keeps it), [u + 4j + 3] the voltage of the step whose forces are recorded
 *     (the first substep's, below). A disabled (open or shorted) motor is left alone.
 *
 * ab_act_dyn (mjcb_act_dyn): the bristle state z is the activation of actuator `id` of the LuGre
 *   numeric (dyntype user, gain and bias 0: it holds the state and applies no force), so z is
 *   MuJoCo simulation state (mjSTATE_ACT), advanced once per mj_step by MuJoCo's own integration,
 *   act += timestep * act_dot. This callback returns the act_dot that makes that Euler update the
 *   EXACT solution of dz/dt = w - r*z over the step with w held (r = sigma0*|w|/g):
 *       z_next = z*E + w*H,  E = exp(-min(r*dt, 700)),  H = (1 - E)/r  (= dt*(1 - r*dt*(1/2 - r*dt/6))
 *       below r*dt = 1e-5, dt at rest),  act_dot = (z_next - z)/dt
 *   (actuator_bench.laws.lugre_observer_step with k = 0: the plant's bristles and the LuGre
 *   observer share the step): stable for any r*dt (the ODE is stiff while sliding), z_next between
 *   z and z_ss = w/r = g*sign(w)/sigma0. Any other user-dynamics actuator gets act_dot = 0.
 *
 * ab_sensor (mjcb_sensor, for a user sensor at the acceleration stage):
 *   - when userdata[0] != 0, records the forces MuJoCo computed in this step - from the state at
 *     its start - and clears the flag, so a caller that sets the flag before stepping a whole
 *     control period gets the forces of its first substep:
 *       userdata[1] = qfrc_constraint[reducer]   (frictionloss constraint)
 *       userdata[2] = qfrc_passive[reducer]      (joint damper + the Stribeck or LuGre term above)
 *       userdata[3] = qfrc_constraint[slack]     (backlash limit)
 *       userdata[4] = qfrc_actuator[reducer]     (the motors)
 *       userdata[8 + j] = actuator_force[j]      (each actuator, j < nout, as nuserdata allows;
 *                                                 slots 5..7 are the wear integral's)
 *     Models opt in with the numeric "actuator_bench_record" = [reducer dof, slack dof] and
 *     nuserdata >= 5.
 *   - gear wear (Archard): with the numeric "actuator_bench_wear" = [reducer dof, slack dof, k_w]
 *     and nuserdata >= 8, the half-width growth since the reset [rad], one left rectangle per
 *     physics step (actuator_bench.laws.archard_wear_rate):
 *       userdata[6] = k_w * |qfrc_constraint[slack]| * |qvel[reducer]| * timestep
 *     the increment of the step that starts at this time (overwritten by a repeated mj_forward at
 *     the same time, so extra forward passes change nothing), committed into userdata[5] by the
 *     first evaluation at a later time (userdata[7] = this time + timestep/2). The growth over
 *     the completed steps is userdata[5] + (userdata[6] if time >= userdata[7] else 0).
 *     MuJoCo's joint range is model data, which callbacks may not write: the plant moves the
 *     slack joint's range to j0 + that growth between control periods.
 */
#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

/* first userdata slot of the per-actuator force record (actuator_bench.passive.NUSERDATA) */
#define AB_FORCES 8

static void chop(const mjModel* m, mjData* d);

static int find_numeric(const mjModel* m, const char* name, int size) {
  for (int i = 0; i < m->nnumeric; i++) {
    if (m->numeric_size[i] >= size && strcmp(m->names + m->name_numericadr[i], name) == 0) {
      return i;
    }
  }
  return -1;
}

/* the LuGre numeric's parameters if this model has a valid one (sigma0, alpha0, ws > 0), else NULL */
static const mjtNum* lugre_params(const mjModel* m, int* dof, int* id) {
  int i = find_numeric(m, "actuator_bench_lugre", 7);
  if (i < 0) {
    return NULL;
  }
  const mjtNum* p = m->numeric_data + m->numeric_adr[i];
  *dof = (int)p[0];
  *id = (int)p[1];
  if (*dof < 0 || *dof >= m->nv || *id < 0 || *id >= m->nactuator || m->actuator_actadr[*id] < 0
      || m->actuator_dyntype[*id] != mjDYN_USER || !(p[2] > 0) || !(p[4] > 0) || !(p[6] > 0)) {
    return NULL;
  }
  return p;
}

/* LuGre's g(w) = alpha0 + alpha1*exp(-min((w/ws)^2, 700)) [N*m] (actuator_bench.laws.lugre_g) */
static mjtNum lugre_g(mjtNum w, const mjtNum* q) {
  mjtNum x = w / q[6];
  mjtNum x2 = x * x;
  return q[4] + q[5] * exp(-(x2 > 700.0 ? 700.0 : x2));
}

void ab_passive(const mjModel* m, mjData* d) {
  int i = find_numeric(m, "actuator_bench_stribeck", 3);
  if (i >= 0) {
    const mjtNum* p = m->numeric_data + m->numeric_adr[i];
    int dof = (int)p[0];
    if (dof >= 0 && dof < m->nv) {
      mjtNum w = d->qvel[dof];
      d->qfrc_passive[dof] += copysign(p[1] * (1.0 - exp(-p[2] * fabs(w))), w);
    }
  }
  int dof, id;
  const mjtNum* q = lugre_params(m, &dof, &id);
  if (q != NULL) {
    mjtNum w = d->qvel[dof];
    mjtNum z = d->act[m->actuator_actadr[id]];
    mjtNum g = lugre_g(w, q);
    mjtNum zd = w - q[2] * fabs(w) * z / g;
    d->qfrc_passive[dof] -= q[2] * z + q[3] * zd;
  }
  chop(m, d);
}

mjtNum ab_act_dyn(const mjModel* m, const mjData* d, int id) {
  int dof, lid;
  const mjtNum* q = lugre_params(m, &dof, &lid);
  if (q == NULL || id != lid) {
    return 0;
  }
  mjtNum dt = m->opt.timestep;
  mjtNum w = d->qvel[dof];
  mjtNum z = d->act[m->actuator_actadr[id]];
  mjtNum g = lugre_g(w, q);
  mjtNum r = q[2] * fabs(w) / g;
  mjtNum rdt = r * dt;
  mjtNum E = exp(-(rdt > 700.0 ? 700.0 : rdt));
  mjtNum H = rdt < 1e-5 ? dt * (1.0 - rdt * (0.5 - rdt / 6.0)) : (1.0 - E) / r;
  mjtNum z_next = z * E + w * H;
  return (z_next - z) / dt;
}

/* motor j's chopper parameters if the model has a valid numeric (count > 0, slots inside userdata) */
static const mjtNum* chopper_params(const mjModel* m, int* u, int* n) {
  int i = find_numeric(m, "actuator_bench_chopper", 2);
  if (i < 0) {
    return NULL;
  }
  const mjtNum* p = m->numeric_data + m->numeric_adr[i];
  *u = (int)p[0];
  *n = (int)p[1];
  if (*n <= 0 || *u < 0 || *u + 4 * *n > m->nuserdata || m->numeric_size[i] < 2 + 2 * *n) {
    return NULL;
  }
  return p + 2;
}

static void chop(const mjModel* m, mjData* d) {
  int u, n;
  const mjtNum* p = chopper_params(m, &u, &n);
  if (p == NULL) {
    return;
  }
  mjtNum h = m->opt.timestep;
  for (int j = 0; j < n; j++) {
    int id = (int)p[2 * j];
    mjtNum ilim = p[2 * j + 1];
    if (id < 0 || id >= m->nactuator || m->actuator_dyntype[id] != mjDYN_DCMOTOR || !(ilim > 0)
        || m->actuator_ctrlnum[id] != 1) {
      continue;
    }
    int c_adr = m->actuator_ctrladr[id];
    if (m->opt.disableactuator & (1 << m->actuator_group[id])) {
      continue;
    }
    mjtNum* slot = d->userdata + u + 4 * j;
    mjtNum c = d->ctrl[c_adr];
    if (slot[2] == 0 || c != slot[1]) {   /* ctrl holds the caller's command (restored, or newly written) */
      slot[0] = c;
    }
    const mjtNum* dyn = m->actuator_dynprm + mjNDYN * id;
    const mjtNum* gain = m->actuator_gainprm + mjNGAIN * id;
    mjtNum R = gain[0], K = gain[1], te = dyn[0];
    int adr = m->actuator_actadr[id];
    if (dyn[2] > 0 && adr >= 0) {   /* thermal: the temperature slot follows slew and integral */
      int t_adr = adr + (dyn[7] > 0) + (gain[5] > 0);
      R *= 1 + gain[2] * (d->act[t_adr] + dyn[4] - gain[3]);
    }
    mjtNum a = 0, i = 0;
    if (te > 0 && adr >= 0) {
      a = exp(-h / te);
      i = d->act[adr + m->actuator_actnum[id] - 1];
    }
    mjtNum w = d->actuator_velocity[m->actuator_outadr[id]];
    mjtNum lo = K * w + R * (-ilim - a * i) / (1 - a);
    mjtNum hi = K * w + R * (ilim - a * i) / (1 - a);
    mjtNum v = slot[0];
    v = v < lo ? lo : (v > hi ? hi : v);
    if (m->actuator_ctrllimited[c_adr]) {
      const mjtNum* range = m->actuator_ctrlrange + 2 * c_adr;
      v = v < range[0] ? range[0] : (v > range[1] ? range[1] : v);
    }
    d->ctrl[c_adr] = v;
    slot[1] = v;
    slot[2] = 1;
  }
}

/* after the step's forward pass: the chopped voltage of the recorded step kept, the command back in ctrl */
static void unchop(const mjModel* m, mjData* d, int record) {
  int u, n;
  const mjtNum* p = chopper_params(m, &u, &n);
  if (p == NULL) {
    return;
  }
  for (int j = 0; j < n; j++) {
    int id = (int)p[2 * j];
    mjtNum* slot = d->userdata + u + 4 * j;
    if (id < 0 || id >= m->nactuator || m->actuator_ctrlnum[id] != 1 || slot[2] == 0) {
      continue;
    }
    if (record) {
      slot[3] = slot[1];
    }
    d->ctrl[m->actuator_ctrladr[id]] = slot[0];
    slot[2] = 0;
  }
}

static void accumulate_wear(const mjModel* m, mjData* d) {
  int i = find_numeric(m, "actuator_bench_wear", 3);
  if (i < 0 || m->nuserdata < 8) {
    return;
  }
  const mjtNum* p = m->numeric_data + m->numeric_adr[i];
  int r = (int)p[0], s = (int)p[1];
  if (r < 0 || r >= m->nv || s < 0 || s >= m->nv || !(p[2] > 0)) {
    return;
  }
  mjtNum dt = m->opt.timestep;
  if (d->time >= d->userdata[7]) {   /* the pending step has completed: commit it */
    d->userdata[5] += d->userdata[6];
    d->userdata[7] = d->time + 0.5 * dt;
  }
  d->userdata[6] = p[2] * fabs(d->qfrc_constraint[s]) * fabs(d->qvel[r]) * dt;
}

void ab_sensor(const mjModel* m, mjData* d, int stage) {
  if (stage != mjSTAGE_ACC) {
    return;
  }
  accumulate_wear(m, d);
  if (m->nuserdata < 5 || d->userdata[0] == 0) {
    unchop(m, d, 0);
    return;
  }
  unchop(m, d, 1);
  int i = find_numeric(m, "actuator_bench_record", 2);
  if (i < 0) {
    return;
  }
  const mjtNum* p = m->numeric_data + m->numeric_adr[i];
  int r = (int)p[0], s = (int)p[1];
  if (r < 0 || r >= m->nv || s < 0 || s >= m->nv) {
    return;
  }
  d->userdata[0] = 0;
  d->userdata[1] = d->qfrc_constraint[r];
  d->userdata[2] = d->qfrc_passive[r];
  d->userdata[3] = d->qfrc_constraint[s];
  d->userdata[4] = d->qfrc_actuator[r];
  for (int j = 0; j < m->nout && AB_FORCES + j < m->nuserdata; j++) {
    d->userdata[AB_FORCES + j] = d->actuator_force[j];
  }
}
