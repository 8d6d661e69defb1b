/* The native closed loop of combined-control: the generated law and MuJoCo, stepped in C.
 *
 * One call of cc_native_run() runs control periods k = k_begin .. k_end - 1 of a run that
 * sim.native set up, doing per period exactly what sim.loops.generated_loop and
 * sim.plant.Plant.step do in Python (the readable reference; a test holds the two to 1e-9):
 *
 *   law:    q, q̇, r(k) into the generated law's input buffer; cc_step(in, out); its return
 *           code and κ(J W⁻¹ Jᵀ) checked; the combined law's integrator q̇_c ← next q̇_c
 *   figures: ‖e‖ into the AIAE sum and the largest error; a sample every `record_every` periods
 *   path:   the platform command's hold, XR4000 speed/acceleration limits and delay line
 *           (sim.servo.CommandPath), into MuJoCo's ctrl
 *   world:  forces at sites and the walls' springs (and dampers) into xfrc_applied
 *   physics: mj_step2, the obstacle contact forces, further substeps, mj_step1
 *   checks: time advanced and no MuJoCo warning, else the run stops as diverged
 *
 * Nothing here is robot-specific: sizes, offsets and the law's entry point come in the run
 * record. The sonar's sweeps are not here: sim.native ends a call at each sweep's period and
 * runs the sweep in Python (numeric.obstacle_avoidance), so the two loops share its code and
 * its random numbers. Divergence, singularity and law failures come back as a status with the
 * values Python needs to raise the same errors with the same messages.
 *
 * Everything that comes from a file was checked in Python before it reaches this code; this
 * code trusts the record's sizes, which sim.native derives from the model itself.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

typedef int (*cc_law_fn)(const double *in, double *out);

enum { CC_OK = 0, CC_DIVERGED = 1, CC_SINGULAR = 2, CC_LAW_FAILED = 3 };

/* Mirrored by sim.native._Run (ctypes): int64 and double fields, then pointers. */
typedef struct {
    /* sizes and mode */
    int64_t n, nv, m, substeps;
    int64_t k_begin, k_end;
    int64_t torque_mode;    /* the torque controller: the platform is force driven, no integrator */
    int64_t record_every;
    int64_t spatial_push;   /* xfrc moments about x and y too (a spatial robot's sites leave z = 0) */
    /* law buffer offsets */
    int64_t q_at, dq_at, dqc_at, ref_at, tau_at, dqcn_at, e_at, x_at, kappa_at;
    /* command path: 0 none (torque platform), 1 plain, 2 held/limited/delayed */
    int64_t path_kind, path_every, path_limits, path_delay, path_k, path_head, path_limited;
    /* world */
    int64_t n_force_bodies, n_appliers, n_walls, n_obstacle_geoms, tool_site, tool_body, track;
    /* recorder */
    int64_t rec_i, rec_size;
    /* results */
    int64_t k_done, status, law_rc, contact_steps;
    int64_t timing;         /* 1: accumulate the law's and the physics' wall time (the bench's breakdown) */
    double dt, max_condition, path_period;
    double bounds[4];       /* max speed, yaw rate, acceleration, yaw acceleration (inf: none) */
    double plant_t, wall_fx, wall_fy, wall_force_magnitude, contact_force;
    double sum_e, max_e, last_e, max_force, max_wall, max_contact, kappa, t_after;
    double law_s, physics_s;
    /* pointers */
    mjModel *model;
    mjData *data;
    cc_law_fn law;
    double *law_in, *law_out;
    const double *REF;      /* (steps + 1, 3 m): r, ṙ, r̈ of each period */
    double *path_held, *path_last, *path_fifo;  /* nv, nv, delay × nv */
    const int64_t *force_bodies, *app_body, *app_site, *obstacle_geoms;
    const double *app_force, *app_start, *app_stop;  /* 2, 1, 1 per applier */
    const double *walls;    /* 6 per wall: point x, y, normal x, y, stiffness, damping */
    double *jac;            /* 3 × nv scratch for a damped wall */
    double *rec_t, *rec_q, *rec_dq, *rec_x, *rec_r, *rec_e, *rec_force, *rec_cmd, *rec_act, *rec_dphi;
    const double *dphi;     /* the law's φ̇ input (for the record) */
} cc_run;

int64_t cc_native_record_size(void) { return (int64_t)sizeof(cc_run); }

/* ‖v‖ for the figures: hypot for a planar task (as math.hypot), else the plain root of the sum
 * of squares, which may differ from math.hypot's in the last bit (only metrics use it). */
static double norm(const double *v, int64_t k) {
    if (k == 2) return hypot(v[0], v[1]);
    double s = 0.0;
    for (int64_t i = 0; i < k; i++) s += v[i] * v[i];
    return sqrt(s);
}

static void push(cc_run *r, int64_t body, const double *p, double fx, double fy) {
    double *row = r->data->xfrc_applied + 6 * body;
    const double *c = r->data->xipos + 3 * body;
    double dx = p[0] - c[0], dy = p[1] - c[1];
    row[0] += fx;
    row[1] += fy;
    if (r->spatial_push) {
        double dz = p[2] - c[2];
        row[3] -= dz * fy;
        row[4] += dz * fx;
    }
    row[5] += dx * fy - dy * fx;
}

/* sim.plant.Plant._apply_world */
static void apply_world(cc_run *r) {
    mjData *d = r->data;
    for (int64_t i = 0; i < r->n_force_bodies; i++) memset(d->xfrc_applied + 6 * r->force_bodies[i], 0, 6 * sizeof(double));
    for (int64_t i = 0; i < r->n_appliers; i++)
        if (r->app_start[i] <= r->plant_t && r->plant_t < r->app_stop[i])
            push(r, r->app_body[i], d->site_xpos + 3 * r->app_site[i], r->app_force[2 * i], r->app_force[2 * i + 1]);
    if (!r->n_walls) return;
    const double *p = d->site_xpos + 3 * r->tool_site;
    double fx = 0.0, fy = 0.0;
    for (int64_t w = 0; w < r->n_walls; w++) {
        const double *wall = r->walls + 6 * w;
        double depth = (wall[0] - p[0]) * wall[2] + (wall[1] - p[1]) * wall[3];
        if (depth > 0.0) {
            double mag = wall[4] * depth;
            if (wall[5] != 0.0) {
                int64_t nv = r->model->nv;
                mj_jacSite(r->model, d, r->jac, NULL, (int)r->tool_site);
                double v0 = 0.0, v1 = 0.0;
                for (int64_t j = 0; j < nv; j++) {
                    v0 += r->jac[j] * d->qvel[j];
                    v1 += r->jac[nv + j] * d->qvel[j];
                }
                double damped = mag - wall[5] * (v0 * wall[2] + v1 * wall[3]);
                mag = damped > 0.0 ? damped : 0.0;
            }
            fx += mag * wall[2];
            fy += mag * wall[3];
        }
    }
    r->wall_fx = fx;
    r->wall_fy = fy;
    r->wall_force_magnitude = hypot(fx, fy);
    if (fx != 0.0 || fy != 0.0) push(r, r->tool_body, p, fx, fy);
}

/* sim.plant.Plant._measure_contacts */
static void measure_contacts(cc_run *r) {
    mjData *d = r->data;
    double total = 0.0, f[6];
    for (int i = 0; i < d->ncon; i++) {
        const mjContact *c = d->contact + i;
        int ours = 0;
        for (int64_t g = 0; g < r->n_obstacle_geoms; g++)
            if (c->geom[0] == r->obstacle_geoms[g] || c->geom[1] == r->obstacle_geoms[g]) ours = 1;
        if (ours) {
            mj_contactForce(r->model, d, i, f);
            total += sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
        }
    }
    r->contact_force = total;
}

/* sim.servo.CommandPath._limit, in place; returns whether it changed the command. */
static int limit(cc_run *r, double *cmd) {
    double vmax = r->bounds[0], wmax = r->bounds[1], amax = r->bounds[2], alpha_max = r->bounds[3];
    double T = r->path_period, *prev = r->path_last, out[3];
    int64_t nv = r->nv;
    memcpy(out, cmd, nv * sizeof(double));
    double dv0 = out[0] - prev[0], dv1 = out[1] - prev[1];
    double step = hypot(dv0, dv1);
    if (step > amax * T) {
        out[0] = prev[0] + dv0 * (amax * T / step);
        out[1] = prev[1] + dv1 * (amax * T / step);
    }
    double dw = out[2] - prev[2], lo = -alpha_max * T, hi = alpha_max * T;
    out[2] = prev[2] + (dw < lo ? lo : (dw > hi ? hi : dw));  /* max(lo, min(hi, dw)) */
    double speed = hypot(out[0], out[1]);
    if (speed > vmax) {
        out[0] *= vmax / speed;
        out[1] *= vmax / speed;
    }
    out[2] = out[2] < -wmax ? -wmax : (out[2] > wmax ? wmax : out[2]);
    int changed = 0;
    for (int64_t i = 0; i < nv; i++) changed |= out[i] != cmd[i];
    memcpy(prev, out, nv * sizeof(double));
    memcpy(cmd, out, nv * sizeof(double));
    return changed;
}

/* sim.servo.CommandPath.__call__: the command the servo acts on this period. */
static const double *path(cc_run *r, const double *u) {
    int64_t k = r->path_k++, nv = r->nv;
    if (k % r->path_every) return r->path_held;
    double cmd[64];
    memcpy(cmd, u, nv * sizeof(double));
    if (r->path_limits && limit(r, cmd)) r->path_limited++;
    if (r->path_delay) {
        double *slot = r->path_fifo + nv * r->path_head;
        double out[64];
        memcpy(out, slot, nv * sizeof(double));
        memcpy(slot, cmd, nv * sizeof(double));
        memcpy(cmd, out, nv * sizeof(double));
        r->path_head = (r->path_head + 1) % r->path_delay;
    }
    memcpy(r->path_held, cmd, nv * sizeof(double));
    return r->path_held;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void record(cc_run *r, int64_t k, const double *cmd) {
    mjData *d = r->data;
    int64_t i = r->rec_i, n = r->n, m = r->m, nv = r->nv;
    r->rec_t[i] = k * r->dt;
    memcpy(r->rec_q + i * n, d->qpos, n * sizeof(double));
    memcpy(r->rec_dq + i * n, d->qvel, n * sizeof(double));
    memcpy(r->rec_x + i * m, r->law_out + r->x_at, m * sizeof(double));
    memcpy(r->rec_r + i * m, r->REF + k * 3 * m, m * sizeof(double));
    memcpy(r->rec_e + i * m, r->law_out + r->e_at, m * sizeof(double));
    r->rec_force[i] = r->wall_force_magnitude + r->contact_force;
    memcpy(r->rec_cmd + i * nv, cmd, nv * sizeof(double));
    memcpy(r->rec_act + i * n, d->qfrc_actuator, n * sizeof(double));
    memcpy(r->rec_dphi + i * n, r->dphi, n * sizeof(double));
    r->rec_i = i + 1;
}

/* One period's physics: sim.plant.Plant.step after the command is in ctrl. 0: diverged. */
static int physics(cc_run *r) {
    mjModel *model = r->model;
    mjData *d = r->data;
    if (r->n_force_bodies) apply_world(r);
    mj_step2(model, d);
    if (r->n_obstacle_geoms) measure_contacts(r);
    for (int64_t s = 1; s < r->substeps; s++) mj_step(model, d);
    mj_step1(model, d);
    double t = d->time;
    int warned = 0;
    for (int w = 0; w < mjNWARNING; w++) warned |= d->warning[w].number != 0;
    r->t_after = t;
    if (t <= r->plant_t || warned) return 0;
    r->plant_t = t;
    return 1;
}

void cc_native_run(cc_run *r) {
    mjData *d = r->data;
    int64_t n = r->n, nv = r->nv, m = r->m;
    double *in = r->law_in, *out = r->law_out;
    const double *tau = out + r->tau_at, *dqc_next = out + r->dqcn_at, *e = out + r->e_at;
    const double *pv = r->torque_mode ? tau : dqc_next;
    double zero_v[64] = {0.0};
    double sum_e = r->sum_e, max_e = r->max_e, en = r->last_e;
    int64_t k = r->k_begin;
    r->status = CC_OK;
    for (; k < r->k_end; k++) {
        memcpy(in + r->q_at, d->qpos, n * sizeof(double));
        memcpy(in + r->dq_at, d->qvel, n * sizeof(double));
        memcpy(in + r->ref_at, r->REF + k * 3 * m, 3 * m * sizeof(double));
        double t0 = r->timing ? now() : 0.0;
        int rc = r->law(in, out);
        if (r->timing) r->law_s += now() - t0;
        if (rc) {
            r->status = CC_LAW_FAILED;
            r->law_rc = rc;
            break;
        }
        double kappa = out[r->kappa_at];
        if (!(0.0 < kappa && kappa <= r->max_condition)) {  /* also NaN */
            r->status = CC_SINGULAR;
            r->kappa = kappa;
            break;
        }
        if (!r->torque_mode) memcpy(in + r->dqc_at, dqc_next, n * sizeof(double));
        en = norm(e, m);
        sum_e += en;
        if (en > max_e) max_e = en;
        if (k % r->record_every == 0) record(r, k, r->torque_mode ? zero_v : pv);
        /* the command into ctrl (sim.plant.Plant.step) */
        double *ctrl = d->ctrl;
        if (r->path_kind == 0) {
            memcpy(ctrl, pv, nv * sizeof(double));
            memcpy(ctrl + nv, tau + nv, (n - nv) * sizeof(double));
        } else {
            const double *cmd = r->path_kind == 1 ? pv : path(r, pv);
            memcpy(ctrl, cmd, nv * sizeof(double));
            memcpy(ctrl + nv, cmd, nv * sizeof(double));
            memcpy(ctrl + 2 * nv, tau + nv, (n - nv) * sizeof(double));
        }
        double t1 = r->timing ? now() : 0.0;
        int ok = physics(r);
        if (r->timing) r->physics_s += now() - t1;
        if (!ok) {
            r->status = CC_DIVERGED;
            k++;  /* the step that diverged was taken (its forces are not tracked, as in Python) */
            break;
        }
        if (r->track) {  /* sim.loops._track_force */
            double f = r->wall_force_magnitude + r->contact_force;
            if (f > r->max_force) r->max_force = f;
            if (r->wall_force_magnitude > r->max_wall) r->max_wall = r->wall_force_magnitude;
            if (r->contact_force > 0) {
                r->contact_steps++;
                if (r->contact_force > r->max_contact) r->max_contact = r->contact_force;
            }
        }
    }
    r->k_done = k;
    r->sum_e = sum_e;
    r->max_e = max_e;
    r->last_e = en;
}

/* Bare physics for the bench: `steps` periods of mj_step2 + mj_step1, nothing else. */
void cc_native_physics(mjModel *model, mjData *d, int64_t steps) {
    for (int64_t k = 0; k < steps; k++) {
        mj_step2(model, d);
        mj_step1(model, d);
    }
}
