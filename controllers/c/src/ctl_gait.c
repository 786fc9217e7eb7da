/* The gait block's stage sequencer (paper, sections 3-4 and 7; controllers/gait/catalogue.py):
 * each stage from the chain measured at its start and target positions of the supports, the
 * fixed ones staying where they are, the target lengths and angles following from the points
 * (eq. 6-11 read backwards).
 *
 *   inchworm  reach (the rear support fixed, every link extends along the heading), then pull
 *             (the front support fixed, every link retracts); backward with the ends exchanged
 *   step      a change of pose (dx, dy in the robot's frame, dpsi) about the midpoint of O1 and
 *             O4: O2, O3 fixed while links 1 and 3 swing O1 and O4 to the new pose, then O1,
 *             O4 fixed while the middle comes onto their line (lengths fitted to the span)
 *   goto      turn towards the goal, crawl (inchworm cycles, the last one landing on the
 *             goal's distance), turn to the goal's heading and step onto the goal pose; a
 *             refused swing is replaced by a quarter of the remaining step */
#include "ctl_math.h"

#ifdef CTL_USE_FLOAT
#define CTL_FMOD fmodf
#define CTL_HYPOT hypotf
#else
#define CTL_FMOD fmod
#define CTL_HYPOT hypot
#endif

enum { PTS = 4 };
static const int kTail[4] = {1, 0, 0, 0}, kHead[4] = {0, 0, 0, 1};
static const int kMiddle[4] = {0, 1, 1, 0}, kEnds[4] = {1, 0, 0, 1};

static int finite_n(const ctl_real *x, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!ctl_finite(x[i])) return 0;
    return 1;
}

/* x mod y with the sign of y (Python's float %). */
static ctl_real py_mod(ctl_real x, ctl_real y) {
    ctl_real m = CTL_FMOD(x, y);
    if (m != 0) {
        if ((y < 0) != (m < 0)) m += y;
    } else {
        m = y < 0 ? -CTL_R(0.0) : CTL_R(0.0);
    }
    return m;
}

static ctl_real sum3(const ctl_real x[3]) { return x[0] + x[1] + x[2]; }
static ctl_real clamp(ctl_real x, ctl_real lo, ctl_real hi) {
    x = x > lo ? x : lo; /* np.clip: minimum(maximum(x, lo), hi) */
    return x < hi ? x : hi;
}

/* O1..O4 of a chain, eq. (6)-(11): O1 + the running sum of l_i u(phi_i). */
static void chain_points(const ctl_chain *c, ctl_real p[PTS][2]) {
    ctl_real sx = 0, sy = 0;
    int i;
    p[0][0] = c->o1_m[0];
    p[0][1] = c->o1_m[1];
    for (i = 0; i < 3; ++i) {
        sx += c->l_m[i] * CTL_COS(c->phi_rad[i]);
        sy += c->l_m[i] * CTL_SIN(c->phi_rad[i]);
        p[i + 1][0] = c->o1_m[0] + sx;
        p[i + 1][1] = c->o1_m[1] + sy;
    }
}

/* The robot's pose: the midpoint of O1 and O4, and the direction from O1 to O4. */
static void body_pose(ctl_real p[PTS][2], ctl_real pose[3]) {
    pose[0] = CTL_R(0.5) * (p[0][0] + p[3][0]);
    pose[1] = CTL_R(0.5) * (p[0][1] + p[3][1]);
    pose[2] = CTL_ATAN2(p[3][1] - p[0][1], p[3][0] - p[0][0]);
}

/* O1..O4 of the straight chain from o1 along heading. */
static void straight_points(const ctl_real o1[2], ctl_real heading, const ctl_real l[3],
                            ctl_real p[PTS][2]) {
    ctl_real ux = CTL_COS(heading), uy = CTL_SIN(heading), cum = 0;
    int i;
    p[0][0] = o1[0] + cum * ux;
    p[0][1] = o1[1] + cum * uy;
    for (i = 0; i < 3; ++i) {
        cum += l[i];
        p[i + 1][0] = o1[0] + cum * ux;
        p[i + 1][1] = o1[1] + cum * uy;
    }
}

/* O1..O4 of the straight chain whose midpoint of O1, O4 and heading are pose. */
static void pose_points(const ctl_real pose[3], const ctl_real l[3], ctl_real p[PTS][2]) {
    ctl_real ux = CTL_COS(pose[2]), uy = CTL_SIN(pose[2]), half = CTL_R(0.5) * sum3(l), cum = 0;
    ctl_real bx = pose[0] - half * ux, by = pose[1] - half * uy;
    int i;
    p[0][0] = bx + cum * ux;
    p[0][1] = by + cum * uy;
    for (i = 0; i < 3; ++i) {
        cum += l[i];
        p[i + 1][0] = bx + cum * ux;
        p[i + 1][1] = by + cum * uy;
    }
}

/* The stage that moves the supports to target with the modes `fixed`: lengths and angles
 * from the target points, each angle continued from the start (no 2 pi jumps). */
static void points_stage(const ctl_chain *start, const int fixed[4], ctl_real t[PTS][2],
                         const ctl_gait_settings *s, ctl_real duration_s, int kind,
                         ctl_gait_stage *out) {
    int i;
    for (i = 0; i < 4; ++i) out->fixed[i] = fixed[i];
    for (i = 0; i < 3; ++i) {
        ctl_real dx = t[i + 1][0] - t[i][0], dy = t[i + 1][1] - t[i][1];
        ctl_real raw = CTL_ATAN2(dy, dx);
        out->l_target_m[i] = CTL_HYPOT(dx, dy);
        out->phi_target_rad[i] =
            start->phi_rad[i] + py_mod(raw - start->phi_rad[i] + CTL_PI, CTL_TWO_PI) - CTL_PI;
    }
    out->duration_s = duration_s;
    out->settle_s = s->settle_s;
    out->kind = kind;
    out->purpose = CTL_PURPOSE_GAIT;
    out->smaller = 0;
    out->fraction = 1;
}

/* One half of the inchworm cycle: reach (extend to l, the rear support fixed) or pull
 * (retract to l, the front support fixed), along the heading. */
static void inchworm_stage(const ctl_chain *start, const ctl_gait_settings *s, int reach,
                           int forward, const ctl_real l[3], ctl_gait_stage *out) {
    ctl_real p[PTS][2], pose[3], t[PTS][2];
    int anchor = reach ? (forward ? 0 : 3) : (forward ? 3 : 0);
    int kind = forward ? (reach ? CTL_KIND_REACH_AHEAD : CTL_KIND_PULL_AHEAD)
                       : (reach ? CTL_KIND_REACH_BACK : CTL_KIND_PULL_BACK);
    chain_points(start, p);
    body_pose(p, pose);
    if (anchor == 0) {
        straight_points(p[0], pose[2], l, t);
    } else {
        ctl_real total = sum3(l), o[2];
        o[0] = p[3][0] - total * CTL_COS(pose[2]);
        o[1] = p[3][1] - total * CTL_SIN(pose[2]);
        straight_points(o, pose[2], l, t);
    }
    points_stage(start, anchor == 0 ? kTail : kHead, t, s, s->stage_time_s, kind, out);
}

/* The two stages that move the pose by (dx, dy) in the robot's frame and dpsi. */
static void step_stages(const ctl_chain *start, const ctl_gait_settings *s, ctl_real dx,
                        ctl_real dy, ctl_real dpsi, ctl_gait_stage *first,
                        ctl_gait_stage *second) {
    ctl_real p[PTS][2], pose[3], c, sn, target[3], nw[PTS][2], swing[PTS][2], duration;
    ctl_chain mid;
    int i;
    chain_points(start, p);
    body_pose(p, pose);
    c = CTL_COS(pose[2]);
    sn = CTL_SIN(pose[2]);
    target[0] = pose[0] + c * dx - sn * dy;
    target[1] = pose[1] + sn * dx + c * dy;
    target[2] = pose[2] + dpsi;
    pose_points(target, start->l_m, nw);
    for (i = 0; i < PTS; ++i) {
        swing[i][0] = p[i][0];
        swing[i][1] = p[i][1];
    }
    swing[0][0] = nw[0][0];
    swing[0][1] = nw[0][1];
    swing[3][0] = nw[3][0];
    swing[3][1] = nw[3][1];
    duration = CTL_FABS(dpsi) / s->turn_rate_rad_s;
    duration = s->stage_time_s > duration ? s->stage_time_s : duration;
    points_stage(start, kMiddle, swing, s, duration, CTL_KIND_SWING, first);
    /* the second stage starts where the first ends; its angles continue from there */
    mid.o1_m[0] = swing[0][0];
    mid.o1_m[1] = swing[0][1];
    for (i = 0; i < 3; ++i) {
        mid.l_m[i] = first->l_target_m[i];
        mid.phi_rad[i] = first->phi_target_rad[i];
    }
    points_stage(&mid, kEnds, nw, s, s->stage_time_s, CTL_KIND_MIDDLE, second);
}

void ctl_gait_fit_lengths(const ctl_real lengths[3], ctl_real total, const ctl_real lo[3],
                          const ctl_real hi[3], ctl_real out[3]) {
    int i, it;
    for (i = 0; i < 3; ++i) out[i] = clamp(lengths[i], lo[i], hi[i]);
    for (it = 0; it < 3; ++it) {
        ctl_real sum = sum3(out), add;
        int free_[3], n = 0;
        for (i = 0; i < 3; ++i) {
            free_[i] = (out[i] > lo[i] && out[i] < hi[i]) || (out[i] == lo[i] && total > sum) ||
                       (out[i] == hi[i] && total < sum);
            n += free_[i];
        }
        if (!n) break;
        for (i = 0; i < 3; ++i) {
            add = (free_[i] ? total - sum : 0) / (ctl_real)n;
            out[i] = clamp(out[i] + add, lo[i], hi[i]);
        }
    }
}

static void margins(const ctl_gait_settings *s, ctl_real lo[3], ctl_real hi[3]) {
    int i;
    for (i = 0; i < 3; ++i) {
        lo[i] = s->l_min_m[i] + s->margin_m;
        hi[i] = s->l_max_m[i] - s->margin_m;
    }
}

/* The step's second stage from the measured state: O1 and O4 stay, O2 and O3 go onto the line
 * between them, the lengths fitted to close the chain. */
static void bring_middle(const ctl_chain *start, const ctl_real lengths[3],
                         const ctl_gait_settings *s, ctl_gait_stage *out) {
    ctl_real p[PTS][2], sx, sy, lo[3], hi[3], l[3], t[PTS][2];
    chain_points(start, p);
    sx = p[3][0] - p[0][0];
    sy = p[3][1] - p[0][1];
    margins(s, lo, hi);
    ctl_gait_fit_lengths(lengths, CTL_HYPOT(sx, sy), lo, hi, l);
    straight_points(p[0], CTL_ATAN2(sy, sx), l, t);
    points_stage(start, kEnds, t, s, s->stage_time_s, CTL_KIND_MIDDLE, out);
}

static int step_fits(const ctl_gait_settings *s, const ctl_chain *start, ctl_real dx,
                     ctl_real dy, ctl_real dpsi) {
    ctl_gait_stage first, second;
    ctl_real lo[3], hi[3];
    int i;
    step_stages(start, s, dx, dy, dpsi, &first, &second);
    margins(s, lo, hi);
    for (i = 0; i < 3; ++i)
        if (!(first.l_target_m[i] >= lo[i]) || !(first.l_target_m[i] <= hi[i])) return 0;
    return 1;
}

ctl_real ctl_gait_largest_step(const ctl_gait_settings *s, const ctl_chain *start,
                               ctl_real dx_m, ctl_real dy_m, ctl_real dpsi_rad) {
    ctl_real lo = 0, hi = 1;
    int it;
    if (!s || !start) return 0;
    if (step_fits(s, start, dx_m, dy_m, dpsi_rad)) return 1;
    for (it = 0; it < 6; ++it) { /* bisection to 1/64 */
        ctl_real mid = CTL_R(0.5) * (lo + hi);
        if (step_fits(s, start, mid * dx_m, mid * dy_m, mid * dpsi_rad))
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

ctl_status ctl_gait_anchors(const int fixed[4], int *a, int *b) {
    int k, first = 0, prev = 0;
    if (!fixed || !a || !b) return CTL_E_NULL;
    for (k = 1; k <= 4; ++k) {
        if (!fixed[k - 1]) continue;
        if (!first) first = k;
        if (prev && k - prev >= 2) { /* a pair enclosing links able to move */
            *a = prev;
            *b = k;
            return CTL_OK;
        }
        prev = k;
    }
    if (!first) return CTL_E_ANCHORS;
    *a = *b = first; /* an open chain about the first fixed support */
    return CTL_OK;
}

ctl_status ctl_gait_settings_check(const ctl_gait_settings *s) {
    int i;
    if (!s) return CTL_E_NULL;
    if (!finite_n(s->l_min_m, 3) || !finite_n(s->l_max_m, 3) || !ctl_finite(s->stage_time_s) ||
        !ctl_finite(s->settle_s) || !ctl_finite(s->margin_m) ||
        !ctl_finite(s->turn_rate_rad_s) || !ctl_finite(s->body_length_m))
        return CTL_E_NONFINITE;
    for (i = 0; i < 3; ++i)
        if (!(s->l_min_m[i] > 0) || !(s->l_max_m[i] >= s->l_min_m[i])) return CTL_E_PARAM;
    if (!(s->stage_time_s >= CTL_R(0.05)) || !(s->stage_time_s <= 600) || !(s->settle_s >= 0) ||
        !(s->settle_s <= 60) || !(s->margin_m >= 0) || !(s->turn_rate_rad_s > 0) ||
        !(s->body_length_m > 0))
        return CTL_E_PARAM;
    if (s->law != CTL_LAW_LINEAR && s->law != CTL_LAW_QUINTIC) return CTL_E_LAW;
    return CTL_OK;
}

static ctl_status gait_base(ctl_gait *g, const ctl_gait_settings *s, int type) {
    ctl_gait zero = {0};
    ctl_status st;
    if (!g || !s) return CTL_E_NULL;
    st = ctl_gait_settings_check(s);
    if (st != CTL_OK) return st;
    *g = zero;
    g->s = *s;
    g->type = type;
    g->forward = 1;
    g->cycles = 1;
    g->stroke = 1;
    ctl_goto_defaults(&g->go);
    return CTL_OK;
}

ctl_status ctl_gait_init_inchworm(ctl_gait *g, const ctl_gait_settings *s, int forward,
                                  long cycles, ctl_real stroke) {
    ctl_status st;
    if (!ctl_finite(stroke)) return g && s ? CTL_E_NONFINITE : CTL_E_NULL;
    st = gait_base(g, s, CTL_GAIT_INCHWORM);
    if (st != CTL_OK) return st;
    if (cycles < 1 || cycles > 100000 || !(stroke > 0) || !(stroke <= 1)) return CTL_E_PARAM;
    g->forward = forward != 0;
    g->cycles = cycles;
    g->stroke = stroke;
    return CTL_OK;
}

ctl_status ctl_gait_init_stepper(ctl_gait *g, const ctl_gait_settings *s, ctl_real dx_m,
                                 ctl_real dy_m, ctl_real dpsi_rad, long cycles) {
    ctl_status st;
    if (!ctl_finite(dx_m) || !ctl_finite(dy_m) || !ctl_finite(dpsi_rad))
        return g && s ? CTL_E_NONFINITE : CTL_E_NULL;
    st = gait_base(g, s, CTL_GAIT_STEPPER);
    if (st != CTL_OK) return st;
    if (cycles < 1 || cycles > 100000) return CTL_E_PARAM;
    g->dx_m = dx_m;
    g->dy_m = dy_m;
    g->dpsi_rad = dpsi_rad;
    g->cycles = cycles;
    return CTL_OK;
}

void ctl_goto_defaults(ctl_goto_params *go) {
    if (!go) return;
    go->tol_bl = CTL_R(0.01);
    go->tol_rad = CTL_R(0.0174532925199432958);      /* 1 degree */
    go->approach_m = CTL_R(0.08);
    go->aim_rad = CTL_R(0.139626340159546366);       /* 8 degrees */
    go->max_turn_rad = CTL_R(0.785398163397448310);  /* 45 degrees */
    go->max_stages = 400;
    go->reverse = 1;
    go->recenter_below = CTL_R(0.5);
}

ctl_status ctl_gait_init_goto(ctl_gait *g, const ctl_gait_settings *s,
                              const ctl_goto_params *go) {
    ctl_goto_params d;
    ctl_status st;
    ctl_goto_defaults(&d);
    if (go) d = *go;
    if (!ctl_finite(d.tol_bl) || !ctl_finite(d.tol_rad) || !ctl_finite(d.approach_m) ||
        !ctl_finite(d.aim_rad) || !ctl_finite(d.max_turn_rad) || !ctl_finite(d.recenter_below))
        return g && s ? CTL_E_NONFINITE : CTL_E_NULL;
    st = gait_base(g, s, CTL_GAIT_GOTO);
    if (st != CTL_OK) return st;
    if (!(d.tol_bl > 0) || !(d.tol_bl <= 1) || !(d.tol_rad > 0) || !(d.tol_rad <= CTL_PI) ||
        !(d.approach_m > 0) || !(d.aim_rad >= 0) || !(d.aim_rad <= CTL_PI) ||
        !(d.max_turn_rad > 0) || !(d.max_turn_rad <= CTL_PI) || d.max_stages < 1 ||
        !(d.recenter_below >= 0) || !(d.recenter_below <= 1))
        return CTL_E_PARAM;
    g->go = d;
    return CTL_OK;
}

ctl_status ctl_gait_set_goal(ctl_gait *g, const ctl_real goal[3]) {
    int i;
    if (!g || !goal) return CTL_E_NULL;
    if (!finite_n(goal, 3)) return CTL_E_NONFINITE;
    for (i = 0; i < 3; ++i) g->goal[i] = goal[i];
    return CTL_OK;
}

static ctl_status check_chain(const ctl_chain *c) {
    int i;
    if (!finite_n(c->o1_m, 2) || !finite_n(c->l_m, 3) || !finite_n(c->phi_rad, 3))
        return CTL_E_NONFINITE;
    for (i = 0; i < 3; ++i)
        if (!(c->l_m[i] > 0)) return CTL_E_PARAM;
    return CTL_OK;
}

void ctl_gait_goal_error(const ctl_gait *g, const ctl_chain *start, ctl_real err[3]) {
    ctl_real p[PTS][2], pose[3], c, s, dx, dy;
    chain_points(start, p);
    body_pose(p, pose);
    c = CTL_COS(pose[2]);
    s = CTL_SIN(pose[2]);
    dx = g->goal[0] - pose[0];
    dy = g->goal[1] - pose[1];
    err[0] = c * dx + s * dy;
    err[1] = -s * dx + c * dy;
    err[2] = py_mod(g->goal[2] - pose[2] + CTL_PI, CTL_TWO_PI) - CTL_PI;
}

int ctl_gait_reached(const ctl_gait *g, const ctl_chain *start) {
    ctl_real e[3];
    if (!g || !start || check_chain(start) != CTL_OK) return 0;
    ctl_gait_goal_error(g, start, e);
    return CTL_HYPOT(e[0], e[1]) <= g->go.tol_bl * g->s.body_length_m &&
           CTL_FABS(e[2]) <= g->go.tol_rad;
}

/* Some link is more than half its half-stroke away from mid-stroke. */
static int off_mid(const ctl_gait_settings *s, const ctl_chain *start) {
    int i;
    for (i = 0; i < 3; ++i) {
        ctl_real mid = CTL_R(0.5) * (s->l_min_m[i] + s->l_max_m[i]);
        ctl_real half = CTL_R(0.5) * (s->l_max_m[i] - s->l_min_m[i]);
        if (CTL_FABS(start->l_m[i] - mid) / half > CTL_R(0.5)) return 1;
    }
    return 0;
}

/* Goto: the step's first stage scaled to fit; links at (or near) a limit, which leave room
 * for a sliver of the step only, go back to mid-stroke first. */
static void goto_step(ctl_gait *g, const ctl_chain *start, ctl_real dx, ctl_real dy,
                      ctl_real dpsi, int purpose, ctl_gait_stage *out) {
    const ctl_gait_settings *s = &g->s;
    ctl_real k = ctl_gait_largest_step(s, start, dx, dy, dpsi);
    if (k == 0 || (k < g->go.recenter_below && off_mid(s, start))) {
        /* back to mid-stroke along the heading, the rear support fixed when the goal is
         * ahead (the front one otherwise): room for the steps */
        ctl_real mid[3];
        int i, forward = dx >= 0, grows;
        for (i = 0; i < 3; ++i) mid[i] = CTL_R(0.5) * (s->l_min_m[i] + s->l_max_m[i]);
        grows = sum3(mid) >= sum3(start->l_m);
        inchworm_stage(start, s, grows == forward, forward, mid, out);
        return;
    }
    step_stages(start, s, k * dx, k * dy, k * dpsi, out, &g->pending);
    out->purpose = g->pending.purpose = purpose;
    g->has_pending = 1;
}

/* Goto: one inchworm cycle that moves the chain by at most distance: reach with the rear
 * support fixed, then pull with the front one fixed (tail and head, or head and tail when
 * not forward), to the retracted lengths or, in the last cycle, to mid-stroke (room for the
 * steps onto the goal). */
static void goto_crawl(ctl_gait *g, const ctl_chain *start, ctl_real distance, int forward,
                       ctl_gait_stage *out) {
    const ctl_gait_settings *s = &g->s;
    ctl_real lo[3], hi[3], mid[3], hn[3], hm[3], pull[3], reach[3], reach_sum, now_sum;
    int i, last;
    margins(s, lo, hi);
    for (i = 0; i < 3; ++i) {
        mid[i] = CTL_R(0.5) * (s->l_min_m[i] + s->l_max_m[i]);
        hn[i] = hi[i] - start->l_m[i];
        hm[i] = hi[i] - mid[i];
    }
    /* the midpoint moves half the head's move in the reach, half the tail's in the pull */
    last = CTL_R(0.5) * sum3(hn) + CTL_R(0.5) * sum3(hm) >= distance;
    for (i = 0; i < 3; ++i) pull[i] = last ? mid[i] : lo[i];
    now_sum = sum3(start->l_m);
    reach_sum = (CTL_R(2.0) * distance + now_sum + sum3(pull)) / CTL_R(2.0);
    for (i = 0; i < 3; ++i) {
        ctl_real floor_ = start->l_m[i] > pull[i] ? start->l_m[i] : pull[i];
        reach[i] = clamp(start->l_m[i] + (reach_sum - now_sum) / CTL_R(3.0), floor_, hi[i]);
    }
    for (i = 0; i < 4; ++i) g->pending.fixed[i] = forward ? kHead[i] : kTail[i];
    for (i = 0; i < 3; ++i) {
        g->pending.phi_target_rad[i] = start->phi_rad[i];
        g->pending.l_target_m[i] = pull[i];
    }
    g->pending.duration_s = s->stage_time_s;
    g->pending.settle_s = s->settle_s;
    g->pending.kind = forward ? CTL_KIND_PULL_AHEAD : CTL_KIND_PULL_BACK;
    g->pending.purpose = CTL_PURPOSE_GAIT;
    g->pending.smaller = 0;
    g->pending.fraction = 1;
    g->has_pending = 1;
    inchworm_stage(start, s, 1, forward, reach, out);
}

static ctl_real wrap_pi(ctl_real a) { return py_mod(a + CTL_PI, CTL_TWO_PI) - CTL_PI; }

/* Goto: how far the robot turns to reach the goal crawling forward (or backward): to face
 * the goal with its head (tail), then to the goal's heading; the crawl is as long either
 * way, so the least-time direction is the one of the least turning. */
ctl_real ctl_goto_turning_rad(ctl_real bearing_rad, ctl_real dpsi_rad, int forward) {
    ctl_real aim = forward ? bearing_rad : wrap_pi(bearing_rad + CTL_PI);
    return CTL_FABS(aim) + CTL_FABS(wrap_pi(dpsi_rad - aim));
}

static int goto_next(ctl_gait *g, long index, const ctl_chain *start, ctl_gait_stage *out) {
    ctl_real e[3], distance;
    if (g->has_pending) { /* the second half of a cycle, rebuilt from the measured state */
        ctl_gait_stage p = g->pending;
        g->has_pending = 0;
        if (p.fixed[0] && p.fixed[3] && !p.fixed[1] && !p.fixed[2]) {
            bring_middle(start, p.l_target_m, &g->s, out);
            out->purpose = p.purpose;
            out->smaller = p.smaller;
        } else {
            inchworm_stage(start, &g->s, 0, p.kind == CTL_KIND_PULL_AHEAD, p.l_target_m, out);
        }
        return 1;
    }
    if (index >= g->go.max_stages || ctl_gait_reached(g, start)) return 0;
    g->replans += 1;
    ctl_gait_goal_error(g, start, e);
    distance = CTL_HYPOT(e[0], e[1]);
    if (distance > g->go.approach_m) {
        ctl_real bearing = CTL_ATAN2(e[1], e[0]);
        int forward = !g->go.reverse || ctl_goto_turning_rad(bearing, e[2], 1) <=
                                            ctl_goto_turning_rad(bearing, e[2], 0);
        ctl_real aim = forward ? bearing : wrap_pi(bearing + CTL_PI);
        if (CTL_FABS(aim) > g->go.aim_rad) {
            ctl_real turn = clamp(aim, -g->go.max_turn_rad, g->go.max_turn_rad);
            goto_step(g, start, 0, 0, turn, CTL_PURPOSE_TURN_TOWARDS, out);
            return 1;
        }
        goto_crawl(g, start, distance - CTL_R(0.5) * g->go.approach_m, forward, out);
        return 1;
    }
    if (CTL_FABS(e[2]) > g->go.max_turn_rad) { /* near: turn to the goal's heading first */
        goto_step(g, start, 0, 0, e[2] < 0 ? -g->go.max_turn_rad : g->go.max_turn_rad,
                  CTL_PURPOSE_TURN_HEADING, out);
        return 1;
    }
    goto_step(g, start, e[0], e[1], e[2], CTL_PURPOSE_STEP_ONTO, out);
    return 1;
}

ctl_status ctl_gait_next(ctl_gait *g, long index, const ctl_chain *start, ctl_gait_stage *stage,
                         int *done) {
    ctl_status st;
    if (!g || !start || !stage || !done) return CTL_E_NULL;
    st = check_chain(start);
    if (st != CTL_OK) return st;
    if (index < 0) return CTL_E_PARAM;
    *done = 0;
    if (g->type == CTL_GAIT_GOTO) {
        *done = !goto_next(g, index, start, stage);
        return CTL_OK;
    }
    if (index >= 2 * g->cycles) {
        *done = 1;
        return CTL_OK;
    }
    if (g->type == CTL_GAIT_INCHWORM) {
        ctl_real l[3];
        int i, first = index % 2 == 0;
        for (i = 0; i < 3; ++i) {
            ctl_real lo = g->s.l_min_m[i], hi = g->s.l_max_m[i];
            ctl_real mid = CTL_R(0.5) * (lo + hi);
            ctl_real half = CTL_R(0.5) * g->stroke * (hi - lo) - g->s.margin_m;
            l[i] = first ? mid + half : mid - half;
        }
        inchworm_stage(start, &g->s, first, g->forward, l, stage);
        return CTL_OK;
    }
    if (index % 2 == 0) { /* stepper: the step, scaled to fit */
        ctl_real k = ctl_gait_largest_step(&g->s, start, g->dx_m, g->dy_m, g->dpsi_rad);
        ctl_real f = k == 0 ? 1 : k; /* none fits: whole, and the message module refuses it */
        step_stages(start, &g->s, f * g->dx_m, f * g->dy_m, f * g->dpsi_rad, stage, &g->pending);
        stage->fraction = g->pending.fraction = k;
        g->has_pending = 1;
        return CTL_OK;
    }
    bring_middle(start, g->pending.l_target_m, &g->s, stage);
    stage->fraction = g->pending.fraction;
    return CTL_OK;
}

ctl_status ctl_gait_instead_of(ctl_gait *g, const ctl_gait_stage *refused,
                               const ctl_chain *start, ctl_gait_stage *stage, int *none) {
    ctl_real e[3];
    ctl_gait_stage r;
    ctl_status st;
    if (!g || !refused || !start || !stage || !none) return CTL_E_NULL;
    st = check_chain(start);
    if (st != CTL_OK) return st;
    *none = 1;
    if (g->type != CTL_GAIT_GOTO || refused->kind != CTL_KIND_SWING) return CTL_OK;
    r = *refused;
    ctl_gait_goal_error(g, start, e);
    g->has_pending = 0;
    step_stages(start, &g->s, CTL_R(0.25) * e[0], CTL_R(0.25) * e[1], CTL_R(0.25) * e[2], stage,
                &g->pending);
    stage->purpose = g->pending.purpose = r.purpose;
    stage->smaller = g->pending.smaller = r.smaller + 1;
    g->has_pending = 1;
    *none = 0;
    return CTL_OK;
}
