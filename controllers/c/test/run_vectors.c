/* Test-vector runner: checks the C library against the Python blocks' records
 * (crawler_env/control/embedded_vectors.py describes the format), then feeds the API bad
 * input. Runs on the host and, through semihosting, on the emulated Cortex-M4 board.
 * Usage: run_vectors FILE. Prints one summary line per record kind; exit status 0 when every
 * record passes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "crawler_ctl.h"

#ifdef CTL_USE_FLOAT
/* float: ~1e-7 per operation; the feed-forward's second differences divide by 4 dt^2 */
#define TOL_REF 5e-5
#define TOL_RNE 1e-5
#define TOL_SET 1e-4
#define PRECISION "float"
/* the gait block's targets from float chains; the gait controller's setpoints carry the
 * observer's estimate, formed from differences of float rates over dt */
#define TOL_GAIT 1e-5
#define TOL_GSET 1e-4
#else
#define TOL_REF 1e-9
#define TOL_RNE 1e-9
#define TOL_SET 1e-9
#define TOL_GAIT 1e-9
#define TOL_GSET 1e-9
#define PRECISION "double"
#endif

typedef struct {
    long n, fail;
    double worst; /* the largest |c - py| / max(1, |py|) */
} tally;

static tally t_task, t_eval, t_rne, t_step, t_bad, t_gait, t_gstep;
static long n_ties, n_stage[5];

static int parse(char **cursor, double *out, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        char *end;
        out[i] = strtod(*cursor, &end);
        if (end == *cursor) return 0;
        *cursor = end;
    }
    return 1;
}

/* |c - e| <= tol max(1, |e|); NaN must meet NaN */
static int close_to(tally *t, double c, double e, double tol) {
    double err;
    if (e != e) return c != c;
    err = fabs(c - e) / (fabs(e) > 1 ? fabs(e) : 1);
    if (!(err <= t->worst)) t->worst = err != err ? 1e300 : (err > t->worst ? err : t->worst);
    return err <= tol;
}

static void count(tally *t, int ok, const char *what, long line) {
    t->n += 1;
    if (!ok) {
        t->fail += 1;
        if (t->fail <= 5) printf("FAIL %s at line %ld\n", what, line);
    }
}

static void report(const char *name, const tally *t, double tol) {
    printf("%-9s %6ld records, %ld failed, worst error %.3g (tolerance %.0e)\n", name, t->n,
           t->fail, t->worst, tol);
}

/* A gait from its vector head: type forward cycles stroke dx dy dpsi, settings[12], goto[8]. */
static int gait_from(const double *v, ctl_gait *g) {
    ctl_gait_settings s;
    ctl_goto_params go;
    int i;
    for (i = 0; i < 3; ++i) {
        s.l_min_m[i] = (ctl_real)v[7 + i];
        s.l_max_m[i] = (ctl_real)v[10 + i];
    }
    s.stage_time_s = (ctl_real)v[13];
    s.settle_s = (ctl_real)v[14];
    s.margin_m = (ctl_real)v[15];
    s.turn_rate_rad_s = (ctl_real)v[16];
    s.body_length_m = (ctl_real)v[17];
    s.law = (int)v[18];
    go.tol_bl = (ctl_real)v[19];
    go.tol_rad = (ctl_real)v[20];
    go.approach_m = (ctl_real)v[21];
    go.aim_rad = (ctl_real)v[22];
    go.max_turn_rad = (ctl_real)v[23];
    go.max_stages = (long)v[24];
    go.reverse = (int)v[25];
    go.recenter_below = (ctl_real)v[26];
    switch ((int)v[0]) {
    case CTL_GAIT_INCHWORM:
        return ctl_gait_init_inchworm(g, &s, (int)v[1], (long)v[2], (ctl_real)v[3]) == CTL_OK;
    case CTL_GAIT_STEPPER:
        return ctl_gait_init_stepper(g, &s, (ctl_real)v[4], (ctl_real)v[5], (ctl_real)v[6],
                                     (long)v[2]) == CTL_OK;
    default:
        return ctl_gait_init_goto(g, &s, &go) == CTL_OK;
    }
}

static void chain_from(const double *v, ctl_chain *c) {
    int i;
    c->o1_m[0] = (ctl_real)v[0];
    c->o1_m[1] = (ctl_real)v[1];
    for (i = 0; i < 3; ++i) {
        c->l_m[i] = (ctl_real)v[2 + i];
        c->phi_rad[i] = (ctl_real)v[5 + i];
    }
}

/* A stage against its 16 numbers: fixed[4] phi[3] l[3] duration settle kind purpose smaller
 * fraction. */
static int stage_is(const ctl_gait_stage *st, const double *v) {
    int i, ok = 1;
    for (i = 0; i < 4; ++i) ok = ok && st->fixed[i] == (int)v[i];
    for (i = 0; i < 3; ++i) {
        ok = close_to(&t_gait, st->phi_target_rad[i], v[4 + i], TOL_GAIT) && ok;
        ok = close_to(&t_gait, st->l_target_m[i], v[7 + i], TOL_GAIT) && ok;
    }
    ok = close_to(&t_gait, st->duration_s, v[10], TOL_GAIT) && ok;
    ok = close_to(&t_gait, st->settle_s, v[11], TOL_GAIT) && ok;
    ok = ok && st->kind == (int)v[12] && st->purpose == (int)v[13] && st->smaller == (int)v[14];
    ok = close_to(&t_gait, st->fraction, v[15], TOL_GAIT) && ok;
    return ok;
}

static void bad_input(void) {
    ctl_params p;
    ctl_controller c;
    ctl_measurement m;
    ctl_output out;
    ctl_task task;
    ctl_reference ref;
    const ctl_real phi0[3] = {0, 0, 0}, dl[3] = {0.05f, 0.05f, 0.05f};
    int law[3] = {0, 0, 0}, i;
    ctl_robot_params(&p);
    memset(&m, 0, sizeof m);
    for (i = 0; i < 3; ++i) m.l_m[i] = p.l0_m[i];
#define EXPECT(call, code) count(&t_bad, (call) == (code), #call, __LINE__)
    EXPECT(ctl_init(NULL, &p), CTL_E_NULL);
    EXPECT(ctl_init(&c, NULL), CTL_E_NULL);
    p.kp[2] = -1;
    EXPECT(ctl_init(&c, &p), CTL_E_PARAM);
    p.kp[2] = (ctl_real)NAN;
    EXPECT(ctl_init(&c, &p), CTL_E_NONFINITE);
    ctl_robot_params(&p);
    p.dt_s = 0;
    EXPECT(ctl_init(&c, &p), CTL_E_PARAM);
    ctl_robot_params(&p);
    p.maneuver_time_s = 2 * p.episode_time_s;
    EXPECT(ctl_init(&c, &p), CTL_E_PARAM);
    ctl_robot_params(&p);
    p.bodies[3].mass_kg = -0.1f;
    EXPECT(ctl_init(&c, &p), CTL_E_PARAM);
    ctl_robot_params(&p);
    p.law = 5;
    EXPECT(ctl_init(&c, &p), CTL_E_LAW);
    ctl_robot_params(&p);
    EXPECT(ctl_init(&c, &p), CTL_OK);
    EXPECT(ctl_step(&c, &m, &out), CTL_E_NOT_STARTED);
    EXPECT(ctl_step(&c, NULL, &out), CTL_E_NULL);
    m.phi_rad[1] = (ctl_real)NAN;
    EXPECT(ctl_start(&c, &m, phi0, dl, dl), CTL_E_NONFINITE);
    m.phi_rad[1] = (ctl_real)INFINITY;
    EXPECT(ctl_start(&c, &m, phi0, dl, dl), CTL_E_NONFINITE);
    m.phi_rad[1] = 0;
    m.l_m[0] = 10 * p.l0_m[0];
    EXPECT(ctl_start(&c, &m, phi0, dl, dl), CTL_E_LENGTH);
    m.l_m[0] = -p.l0_m[0];
    EXPECT(ctl_start(&c, &m, phi0, dl, dl), CTL_E_LENGTH);
    m.l_m[0] = p.l0_m[0];
    {
        ctl_real big[3] = {0.05f, 100, 0.05f}, neg[3] = {0.05f, -0.01f, 0.05f};
        EXPECT(ctl_start(&c, &m, phi0, big, dl), CTL_E_PARAM);
        EXPECT(ctl_start(&c, &m, phi0, dl, neg), CTL_E_PARAM);
    }
    EXPECT(ctl_start(&c, &m, phi0, dl, dl), CTL_OK); /* a straight chain, held still */
    EXPECT(ctl_step(&c, &m, &out), CTL_OK);
    m.dl_m_s[2] = (ctl_real)NAN;
    EXPECT(ctl_step(&c, &m, &out), CTL_E_NONFINITE);
    m.dl_m_s[2] = 0;
    m.l_m[1] = 5 * p.l0_m[1];
    EXPECT(ctl_step(&c, &m, &out), CTL_E_LENGTH);
    EXPECT(ctl_task_init(&task, phi0, phi0, p.l0_m, dl, dl, phi0, NULL, 0, 1, 4, NULL),
           CTL_E_NULL);
    EXPECT(ctl_task_init(&task, phi0, phi0, p.l0_m, dl, dl, phi0, NULL, 0, 1, 4, law), CTL_OK);
    EXPECT(ctl_corrector_eval(&task, (ctl_real)NAN, &ref), CTL_E_NONFINITE);
    EXPECT(ctl_corrector_eval(&task, 2, &ref), CTL_OK); /* clamped to tau = 1 */
    EXPECT(ctl_corrector_eval(NULL, 0, &ref), CTL_E_NULL);
    {   /* the gait block */
        static ctl_gait g;
        static ctl_gait_controller gc;
        ctl_gait_settings s;
        ctl_gait_params gp;
        ctl_gait_stage st;
        ctl_gait_output go;
        ctl_chain ch = {{0, 0}, {0.2f, 0.2f, 0.2f}, {0, 0, 0}};
        const ctl_real bad_goal[3] = {0, (ctl_real)NAN, 0}, here[3] = {0, 0, 0};
        int done, fixed[4] = {0, 0, 0, 0}, a, b;
        ctl_gait_robot_settings(&s);
        ctl_gait_robot_params(&gp);
        EXPECT(ctl_gait_init_inchworm(NULL, &s, 1, 1, 1), CTL_E_NULL);
        EXPECT(ctl_gait_init_inchworm(&g, &s, 1, 0, 1), CTL_E_PARAM);
        EXPECT(ctl_gait_init_inchworm(&g, &s, 1, 1, (ctl_real)NAN), CTL_E_NONFINITE);
        EXPECT(ctl_gait_init_inchworm(&g, &s, 1, 1, 1.5f), CTL_E_PARAM);
        EXPECT(ctl_gait_init_stepper(&g, &s, 0, (ctl_real)INFINITY, 0, 1), CTL_E_NONFINITE);
        s.stage_time_s = 0.01f;
        EXPECT(ctl_gait_init_stepper(&g, &s, 0, 0, 0.5f, 1), CTL_E_PARAM);
        ctl_gait_robot_settings(&s);
        s.l_max_m[1] = 0.1f; /* below l_min */
        EXPECT(ctl_gait_init_goto(&g, &s, NULL), CTL_E_PARAM);
        ctl_gait_robot_settings(&s);
        s.law = 3;
        EXPECT(ctl_gait_init_goto(&g, &s, NULL), CTL_E_LAW);
        ctl_gait_robot_settings(&s);
        EXPECT(ctl_gait_init_goto(&g, &s, NULL), CTL_OK);
        EXPECT(ctl_gait_set_goal(&g, bad_goal), CTL_E_NONFINITE);
        EXPECT(ctl_gait_next(&g, 0, &ch, &st, NULL), CTL_E_NULL);
        ch.phi_rad[2] = (ctl_real)NAN;
        EXPECT(ctl_gait_next(&g, 0, &ch, &st, &done), CTL_E_NONFINITE);
        ch.phi_rad[2] = 0;
        ch.l_m[1] = -0.1f;
        EXPECT(ctl_gait_next(&g, 0, &ch, &st, &done), CTL_E_PARAM);
        ch.l_m[1] = 0.2f;
        EXPECT(ctl_gait_next(&g, -1, &ch, &st, &done), CTL_E_PARAM);
        EXPECT(ctl_gait_anchors(fixed, &a, &b), CTL_E_ANCHORS);
        EXPECT(ctl_gait_controller_step(&gc, &m, NULL, &go), CTL_E_NOT_STARTED);
        gp.force_limit[3] = 0;
        EXPECT(ctl_gait_controller_init(&gc, &gp, &g), CTL_E_PARAM);
        ctl_gait_robot_params(&gp);
        gp.dl_max_m[0] = 10; /* beyond the stroke */
        EXPECT(ctl_gait_controller_init(&gc, &gp, &g), CTL_E_PARAM);
        ctl_gait_robot_params(&gp);
        gp.observer_time_s = (ctl_real)NAN;
        EXPECT(ctl_gait_controller_init(&gc, &gp, &g), CTL_E_NONFINITE);
        ctl_gait_robot_params(&gp);
        EXPECT(ctl_gait_controller_init(&gc, &gp, &g), CTL_OK);
        m.l_m[1] = p.l0_m[1];
        EXPECT(ctl_gait_controller_step(&gc, &m, bad_goal, &go), CTL_E_NONFINITE);
        m.dphi_rad_s[0] = (ctl_real)NAN;
        EXPECT(ctl_gait_controller_step(&gc, &m, NULL, &go), CTL_E_NONFINITE);
        m.dphi_rad_s[0] = 0;
        m.l_m[2] = 10 * p.l0_m[2];
        EXPECT(ctl_gait_controller_step(&gc, &m, NULL, &go), CTL_E_LENGTH);
        m.l_m[2] = p.l0_m[2];
        EXPECT(ctl_gait_controller_step(&gc, &m, here, &go), CTL_OK); /* the goal at the pose */
        EXPECT(go.done, 1);
    }
#undef EXPECT
}

int main(int argc, char **argv) {
    static char buf[4096];
    FILE *f;
    long line = 0;
    int have_task = 0, failed;
    ctl_task task;
    ctl_params params;
    ctl_controller ctl;
    static ctl_gait gait;
    static ctl_gait_stage last;
    static ctl_gait_controller gctl;
    int have_gait = 0, have_gctl = 0;
    ctl_robot_params(&params);
    if (argc < 2) {
        printf("usage: run_vectors FILE\n");
        return 2;
    }
    f = fopen(argv[1], "r");
    if (!f) {
        printf("run_vectors: cannot open %s\n", argv[1]);
        return 2;
    }
    while (fgets(buf, sizeof buf, f)) {
        char *cur = buf + 1;
        double v[64] = {0};
        int i, ok = 1;
        ++line;
        switch (buf[0]) {
        case 'I':
            while (*cur == ' ') ++cur;
            cur[strcspn(cur, "\r\n")] = 0;
            if (strcmp(cur, ctl_robot_id()) != 0) {
                printf("FAIL: vectors are for robot %s, this build is for %s\n", cur,
                       ctl_robot_id());
                return 1;
            }
            break;
        case 'T': {
            ctl_real phn[3], phk[3], l0[3], dmax[3], dmin[3], o1[2], lt[3];
            int law[3];
            ok = parse(&cur, v, 28);
            for (i = 0; i < 3; ++i) {
                phn[i] = (ctl_real)v[1 + i];
                phk[i] = (ctl_real)v[4 + i];
                l0[i] = (ctl_real)v[7 + i];
                dmax[i] = (ctl_real)v[10 + i];
                dmin[i] = (ctl_real)v[13 + i];
                lt[i] = (ctl_real)v[19 + i];
                law[i] = (int)v[25 + i];
            }
            o1[0] = (ctl_real)v[16];
            o1[1] = (ctl_real)v[17];
            {
                int code = (int)ctl_task_init(&task, phn, phk, l0, dmax, dmin, o1,
                                              v[18] != 0 ? lt : NULL, (ctl_real)v[22],
                                              (int)v[23], (int)v[24], law);
                ok = ok && code == (int)v[0];
                have_task = code == 0;
            }
            count(&t_task, ok, "task", line);
            break;
        }
        case 'E': {
            ctl_reference r;
            int tie;
            ok = have_task && parse(&cur, v, 12);
            if (ok) {
                ok = ctl_corrector_eval(&task, (ctl_real)v[0], &r) == CTL_OK;
#ifdef CTL_USE_FLOAT
                tie = v[3] != 0;
#else
                tie = v[2] != 0;
#endif
                n_ties += tie;
                if (r.stage >= 0 && r.stage < 5) n_stage[r.stage] += 1;
                ok = ok && (tie || r.stage == (int)v[1]);
                for (i = 0; i < 3; ++i) {
                    ok = close_to(&t_eval, r.l_m[i], v[4 + i], TOL_REF) && ok;
                    ok = close_to(&t_eval, r.phi_rad[i], v[7 + i], TOL_REF) && ok;
                }
                ok = close_to(&t_eval, r.o1_m[0], v[10], TOL_REF) && ok;
                ok = close_to(&t_eval, r.o1_m[1], v[11], TOL_REF) && ok;
            }
            count(&t_eval, ok, "corrector", line);
            break;
        }
        case 'R': {
            ctl_real q[8], qd[8], qdd[8], out[8];
            ok = parse(&cur, v, 32);
            for (i = 0; i < 8; ++i) {
                q[i] = (ctl_real)v[i];
                qd[i] = (ctl_real)v[8 + i];
                qdd[i] = (ctl_real)v[16 + i];
            }
            ctl_chain_rne(params.bodies, q, qd, qdd, out);
            for (i = 0; i < 8; ++i) ok = close_to(&t_rne, out[i], v[24 + i], TOL_RNE) && ok;
            count(&t_rne, ok, "rne", line);
            break;
        }
        case 'S':
            ok = parse(&cur, v, 4);
            ctl_robot_params(&params);
            params.law = (int)v[0];
            params.maneuver_time_s = (ctl_real)v[1];
            params.episode_time_s = (ctl_real)v[2];
            params.dt_s = (ctl_real)v[3];
            ok = ok && ctl_init(&ctl, &params) == CTL_OK;
            count(&t_step, ok, "init", line);
            break;
        case 'A': {
            ctl_measurement m;
            ctl_real target[3], dmax[3], dmin[3];
            ok = parse(&cur, v, 21);
            for (i = 0; i < 3; ++i) {
                m.l_m[i] = (ctl_real)v[i];
                m.phi_rad[i] = (ctl_real)v[3 + i];
                m.dl_m_s[i] = (ctl_real)v[6 + i];
                m.dphi_rad_s[i] = (ctl_real)v[9 + i];
                target[i] = (ctl_real)v[12 + i];
                dmax[i] = (ctl_real)v[15 + i];
                dmin[i] = (ctl_real)v[18 + i];
            }
            ok = ok && ctl_start(&ctl, &m, target, dmax, dmin) == CTL_OK;
            count(&t_step, ok, "start", line);
            break;
        }
        case 'K': {
            ctl_measurement m;
            ctl_output out;
            ok = parse(&cur, v, 19);
            for (i = 0; i < 3; ++i) {
                m.l_m[i] = (ctl_real)v[i];
                m.phi_rad[i] = (ctl_real)v[3 + i];
                m.dl_m_s[i] = (ctl_real)v[6 + i];
                m.dphi_rad_s[i] = (ctl_real)v[9 + i];
            }
            ok = ok && ctl_step(&ctl, &m, &out) == CTL_OK;
            if (ok) {
                for (i = 0; i < 5; ++i)
                    ok = close_to(&t_step, out.setpoint[i], v[12 + i], TOL_SET) && ok;
                ok = ok && out.motion_impossible == (int)v[18];
#ifndef CTL_USE_FLOAT
                ok = ok && out.stage == (int)v[17];
#endif
            }
            count(&t_step, ok, "step", line);
            break;
        }
        case 'G':
            ok = parse(&cur, v, 27) && gait_from(v, &gait);
            have_gait = ok;
            count(&t_gait, ok, "gait", line);
            break;
        case 'N': {
            ctl_chain c;
            ctl_real goal[3];
            int done = 0;
            ok = have_gait && parse(&cur, v, 29);
            if (ok) {
                for (i = 0; i < 3; ++i) goal[i] = (ctl_real)v[1 + i];
                chain_from(v + 4, &c);
                if (gait.type == CTL_GAIT_GOTO) ctl_gait_set_goal(&gait, goal);
                ok = ctl_gait_next(&gait, (long)v[0], &c, &last, &done) == CTL_OK;
                ok = ok && done == (int)v[12] && (done || stage_is(&last, v + 13));
            }
            count(&t_gait, ok, "gait stage", line);
            break;
        }
        case 'O': {
            ctl_chain c;
            ctl_gait_stage other;
            int none = 0;
            ok = have_gait && parse(&cur, v, 25);
            if (ok) {
                chain_from(v, &c);
                ok = ctl_gait_instead_of(&gait, &last, &c, &other, &none) == CTL_OK;
                ok = ok && none == (int)v[8] && (none || stage_is(&other, v + 9));
                if (!none) last = other;
            }
            count(&t_gait, ok, "instead_of", line);
            break;
        }
        case 'P': {
            ctl_chain c;
            ok = have_gait && parse(&cur, v, 12);
            if (ok) {
                chain_from(v, &c);
                ok = close_to(&t_gait,
                              ctl_gait_largest_step(&gait.s, &c, (ctl_real)v[8], (ctl_real)v[9],
                                                    (ctl_real)v[10]),
                              v[11], TOL_GAIT);
            }
            count(&t_gait, ok, "largest_step", line);
            break;
        }
        case 'F': {
            ctl_real l[3], lo[3], hi[3], o[3];
            ok = parse(&cur, v, 13);
            for (i = 0; i < 3; ++i) {
                l[i] = (ctl_real)v[i];
                lo[i] = (ctl_real)v[4 + i];
                hi[i] = (ctl_real)v[7 + i];
            }
            ctl_gait_fit_lengths(l, (ctl_real)v[3], lo, hi, o);
            for (i = 0; i < 3; ++i) ok = close_to(&t_gait, o[i], v[10 + i], TOL_GAIT) && ok;
            count(&t_gait, ok, "fit_lengths", line);
            break;
        }
        case 'W': {
            ctl_gait_params gp;
            ok = parse(&cur, v, 29) && gait_from(v, &gait);
            ctl_gait_robot_params(&gp);
            gp.ctl.dt_s = (ctl_real)v[27];
            gp.ctl.maneuver_time_s = gp.ctl.episode_time_s = (ctl_real)v[28];
            ok = ok && ctl_gait_controller_init(&gctl, &gp, &gait) == CTL_OK;
            have_gctl = ok;
            count(&t_gstep, ok, "gait controller", line);
            break;
        }
        case 'X': {
            ctl_measurement m;
            ctl_gait_output out;
            ctl_real goal[3];
            ok = have_gctl && parse(&cur, v, 27);
            for (i = 0; i < 3; ++i) {
                m.l_m[i] = (ctl_real)v[i];
                m.phi_rad[i] = (ctl_real)v[3 + i];
                m.dl_m_s[i] = (ctl_real)v[6 + i];
                m.dphi_rad_s[i] = (ctl_real)v[9 + i];
                goal[i] = (ctl_real)v[12 + i];
            }
            ok = ok && ctl_gait_controller_step(&gctl, &m, goal, &out) == CTL_OK;
            if (ok) {
                for (i = 0; i < 5; ++i)
                    ok = close_to(&t_gstep, out.setpoint[i], v[15 + i], TOL_GSET) && ok;
                for (i = 0; i < 4; ++i) ok = ok && out.support_fixed[i] == (int)v[20 + i];
                ok = ok && out.new_stage == (int)v[24] && out.stage_index == (long)v[25] &&
                     out.done == (int)v[26];
            }
            count(&t_gstep, ok, "gait step", line);
            break;
        }
        default:
            break;
        }
    }
    fclose(f);
    bad_input();
    printf("crawler_ctl vectors, %s build, robot %s\n", PRECISION, ctl_robot_id());
    report("tasks", &t_task, 0);
    report("corrector", &t_eval, TOL_REF);
    printf("          stages 0/1/2/3/4: %ld %ld %ld %ld %ld; %ld samples at a threshold\n",
           n_stage[0], n_stage[1], n_stage[2], n_stage[3], n_stage[4], n_ties);
    report("dynamics", &t_rne, TOL_RNE);
    report("control", &t_step, TOL_SET);
    report("gait", &t_gait, TOL_GAIT);
    report("gait loop", &t_gstep, TOL_GSET);
    report("bad input", &t_bad, 0);
    failed = t_task.fail || t_eval.fail || t_rne.fail || t_step.fail || t_bad.fail ||
             t_gait.fail || t_gstep.fail || !t_eval.n || !t_rne.n || !t_step.n || !t_gait.n ||
             !t_gstep.n;
    printf("%s\n", failed ? "FAIL" : "PASS");
    return failed ? 1 : 0;
}
