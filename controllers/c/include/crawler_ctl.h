/*
 * crawler_ctl: the paper's control system for the three-link crawling robot, for the robot's
 * own computer (Vorochaeva & Savin 2020; equation numbers are the paper's).
 *
 *   reference-input block  ctl_task_init / ctl_corrector_eval: the three-stage length
 *                          corrector 2 -> 1 -> 3, the singular position (stage 4, "motion
 *                          impossible"), the angle laws (section 5, eq. 12-30, 46)
 *   link control block     ctl_chain_rne (closed-form planar dynamics of the chain) and
 *                          ctl_step: PD with feed-forward as servo setpoints (eq. 41)
 *   controller             ctl_init / ctl_start / ctl_step: the paper's configuration change
 *                          (O1 and O4 fixed, eq. 4-5), planned before the motion, then one
 *                          call per control step
 *   gait block             ctl_gait_*: the stage sequencer of the cyclic gaits (inchworm,
 *                          turns, shifts) and the goal-seeking gait's decisions
 *   gait controller        ctl_gait_controller_*: stage after stage from the measured chain,
 *                          each planned by the corrector and tracked by the link control block
 *
 * C99, no dynamic memory, no global mutable state: everything lives in caller-owned structs.
 * Build with -DCTL_USE_FLOAT for single precision (ctl_real = float), else double.
 * Units: metres, radians, seconds, newtons; angles counter-clockwise from +x.
 */
#ifndef CRAWLER_CTL_H
#define CRAWLER_CTL_H

#ifdef __cplusplus
extern "C" {
#endif

#ifdef CTL_USE_FLOAT
typedef float ctl_real;
#else
typedef double ctl_real;
#endif

/* The interface version: bumped whenever a struct below changes layout. */
#define CTL_ABI_VERSION 1

/* Status codes of every function that can fail. 0 is success; the others say what was
 * wrong, and the output structs are left unchanged (ctl_step: the setpoints hold the last
 * good ones). */
typedef enum ctl_status {
    CTL_OK = 0,
    CTL_E_NULL = 1,        /* a required pointer is NULL */
    CTL_E_NONFINITE = 2,   /* a measurement or parameter is NaN or infinite */
    CTL_E_PARAM = 3,       /* a parameter is out of its documented range */
    CTL_E_LENGTH = 4,      /* a measured length is outside the drive's stroke (with tolerance) */
    CTL_E_ANCHORS = 5,     /* anchors are not 1 <= a <= b <= 4 */
    CTL_E_CLOSURE = 6,     /* the target moves a fixed support (eq. 4, 6-7) */
    CTL_E_BRANCH = 7,      /* the target's joint angle phi2 - phi1 is on another 2 pi branch,
                            * or a link between two adjacent fixed supports would turn */
    CTL_E_NOT_STARTED = 8, /* ctl_step before a successful ctl_start */
    CTL_E_LAW = 9          /* unknown angle law */
} ctl_status;

/* Stage / region codes as in the paper: the link being corrected, 4 = singular position;
 * 0 = open chain (no closed chain between fixed supports). */
enum { CTL_STAGE_OPEN = 0, CTL_STAGE_LINK1 = 1, CTL_STAGE_LINK2 = 2, CTL_STAGE_LINK3 = 3,
       CTL_STAGE_SINGULAR = 4 };

/* Angle laws s(tau) of the gait block: phi^law = phi^0n + s (phi^0k - phi^0n). */
enum { CTL_LAW_LINEAR = 0,  /* s = tau, the paper's eq. (46) */
       CTL_LAW_QUINTIC = 1  /* s = 10 tau^3 - 15 tau^4 + 6 tau^5, rest to rest */ };

/* ---------------------------------------------------------------------------------------
 * Reference-input block: one motion with its fixed supports O_a, O_b.
 * ------------------------------------------------------------------------------------- */
typedef struct ctl_task {
    ctl_real phi_n_rad[3];   /* initial absolute angles phi_i^0n */
    ctl_real phi_k_rad[3];   /* target angles phi_i^0k */
    ctl_real l0_m[3];        /* initial lengths l_i^0 */
    ctl_real l_target_m[3];  /* lengths at the end (l0 for the paper's maneuver) */
    ctl_real l_min_m[3];     /* eq. (18), floored at 0 */
    ctl_real l_max_m[3];     /* eq. (18) */
    ctl_real o1_m[2];        /* O1 at the start */
    ctl_real points_m[4][2]; /* O1..O4 at the start, eq. (6)-(11) */
    ctl_real eps_l_m;        /* epsilon of the comparator, eq. (20) */
    ctl_real joint2_turns_rad; /* 2 pi k: the branch of phi2 - phi1 at the start */
    int anchor_a, anchor_b;  /* fixed supports, 1 <= a <= b <= 4 (paper: 1, 4) */
    int law[3];              /* CTL_LAW_* of links 1, 2, 3 */
} ctl_task;

/* Build a task; checks it as the Python CorrectorTask does.
 * l_target_m: NULL for l0. dl_max_m, dl_min_m: limits of eq. (18), >= 0.
 * eps_l_m in [0, 0.01 min(l0)]. Returns CTL_OK, CTL_E_NULL, CTL_E_NONFINITE, CTL_E_PARAM
 * (l0 <= 0, dl < 0, eps out of range, l_target outside the limits), CTL_E_ANCHORS,
 * CTL_E_CLOSURE, CTL_E_BRANCH or CTL_E_LAW. */
ctl_status ctl_task_init(ctl_task *task, const ctl_real phi_n_rad[3],
                         const ctl_real phi_k_rad[3], const ctl_real l0_m[3],
                         const ctl_real dl_max_m[3], const ctl_real dl_min_m[3],
                         const ctl_real o1_m[2], const ctl_real *l_target_m,
                         ctl_real eps_l_m, int anchor_a, int anchor_b, const int law[3]);

/* The block's output at one normalised time. */
typedef struct ctl_reference {
    ctl_real l_m[3];     /* reference lengths l_i* */
    ctl_real phi_rad[3]; /* reference angles phi_i*, continued (no 2 pi jumps) */
    ctl_real o1_m[2];    /* reference O1 (constant when O1 is fixed) */
    int stage;           /* CTL_STAGE_*: the first of 2, 1, 3 whose comparator (20) gives 0 */
} ctl_reference;

/* The references at tau = t / T (clamped to [0, 1]; NaN gives CTL_E_NONFINITE). At a
 * singular position (stage 4) the lengths and angles are the stage-3 solution, whose l3*
 * lies beyond its limit (NaN where the chain degenerates to a zero-length link). */
ctl_status ctl_corrector_eval(const ctl_task *task, ctl_real tau, ctl_reference *out);

/* ---------------------------------------------------------------------------------------
 * Closed-form dynamics of the planar chain (the link control block's feed-forward).
 * Six rigid bodies: link i's outer element (with its support pad) and inner element.
 * ------------------------------------------------------------------------------------- */
typedef struct ctl_body {
    ctl_real mass_kg;
    ctl_real com_m[2];      /* centre of mass in the body frame */
    ctl_real izz_kg_m2;     /* inertia about the vertical axis through the centre of mass */
    ctl_real pos_m[2];      /* the body frame's origin in its parent's frame */
} ctl_body;

/* Generalised coordinates q = (x_O1, y_O1, yaw, s1, s2, s3, h2, h3): O1, link 1's angle,
 * the slides (l_i - l_i^0) and the rotary drives (phi2 - phi1, phi3 - phi2). Writes the
 * forces M(q) qdd + c(q, qd) of all eight rows (recursive Newton-Euler; gravity is normal to
 * the plane and loads no row). */
void ctl_chain_rne(const ctl_body bodies[6], const ctl_real q[8], const ctl_real qd[8],
                   const ctl_real qdd[8], ctl_real force[8]);

/* ---------------------------------------------------------------------------------------
 * The controller for the configuration change (CrawlerReconfigure): plan, then track.
 * ------------------------------------------------------------------------------------- */
typedef struct ctl_params {
    ctl_real l0_m[3];            /* nominal lengths l_i^0 (the drives' zero), > 0 */
    ctl_real stroke_min_m[3];    /* the slides' physical range, l - l0 in [min, max] */
    ctl_real stroke_max_m[3];
    ctl_real length_tol_m;       /* a measured length this far beyond the stroke is refused */
    ctl_real hinge_range_rad;    /* |phi2 - phi1|, |phi3 - phi2| <= this, in (0, pi] */
    ctl_real kp[5];              /* servo gains of l1, l2, l3, hinge 2, hinge 3, > 0 */
    ctl_real kv[5];              /* k_d of eq. (41), >= 0 */
    ctl_real damping[5];         /* mu of eq. (40), >= 0 */
    ctl_real armature[5];        /* drive inertia not in the bodies, >= 0 */
    ctl_body bodies[6];          /* masses >= 0, inertias >= 0 */
    ctl_real dt_s;               /* control period, in (0, 10] */
    ctl_real maneuver_time_s;    /* T, in (0, episode_time_s] */
    ctl_real episode_time_s;     /* length of the reference (held at the target after T) */
    ctl_real eps_l_m;            /* comparator epsilon of eq. (20) */
    ctl_real eps_phi_rad;        /* epsilon of the final comparison (38)-(39), in [0, 0.1] */
    int law;                     /* CTL_LAW_* of the side links */
    int feedforward;             /* 1: eq. (41) with the model's J q*'' + mu q*' - f_ext */
} ctl_params;

/* One measurement of the chain. */
typedef struct ctl_measurement {
    ctl_real l_m[3];        /* link lengths */
    ctl_real phi_rad[3];    /* absolute link angles */
    ctl_real dl_m_s[3];     /* length rates */
    ctl_real dphi_rad_s[3]; /* angular rates */
} ctl_measurement;

/* What one control step returns. */
typedef struct ctl_output {
    ctl_real setpoint[5];  /* drive setpoints: l_i - l_i^0 [m] (3), hinge angles [rad] (2) */
    ctl_real action[5];    /* the same normalised to [-1, 1] over the drives' ranges */
    int support_fixed[4];  /* 1: O_k on its f_max pad (fixed), 0: on its f_min pad (free) */
    int stage;             /* corrector stage of the planned reference now (CTL_STAGE_*; also
                            * when held), -1 when no reference could be formed (the target
                            * does not close onto the measured start) */
    int motion_impossible; /* 1: the plan met a singular position or a drive's range; held */
    int target_reached;    /* eq. (38)-(39) on the measured angles */
    ctl_real phi2_actual_rad; /* eq. (34)-(37) with (17) */
} ctl_output;

/* Everything the controller keeps; owned by the caller (no allocation). */
typedef struct ctl_controller {
    ctl_params p;
    ctl_task task;
    ctl_real ctrl_lo[5], ctrl_hi[5]; /* the drives' ranges of this maneuver */
    ctl_real hold_q[5];     /* setpoints held when the motion is impossible */
    ctl_real o4_m[2];       /* O4 of the start, for eq. (36)-(37) */
    ctl_real phi_target_rad[3];
    long rows;              /* reference samples: ceil(episode / dt) + 3, row 0 at t = -dt */
    long k;                 /* control steps since ctl_start */
    int started, moving, motion_impossible;
    long cache_row[5];      /* the last five reference rows formed (row r in slot r % 5) */
    int cache_stage[5];
    ctl_real cache[5][8];
} ctl_controller;

/* Check the parameters and reset the controller. CTL_E_NULL, CTL_E_NONFINITE, CTL_E_PARAM. */
ctl_status ctl_init(ctl_controller *c, const ctl_params *p);

/* Plan a configuration change from the measured start (at t = 0) to phi_target_rad with the
 * drives' limits dl_max_m, dl_min_m (relative to l0, >= 0, within the stroke): closes the
 * measured start onto the target, forms the references, and checks every sample for a
 * singular position and the rotary drives' range. A motion found impossible is not an error:
 * CTL_OK, and the controller holds the start (ctl_output.motion_impossible). */
ctl_status ctl_start(ctl_controller *c, const ctl_measurement *m,
                     const ctl_real phi_target_rad[3], const ctl_real dl_max_m[3],
                     const ctl_real dl_min_m[3]);

/* One control step at t = k dt (k counts the calls since ctl_start, from 0). */
ctl_status ctl_step(ctl_controller *c, const ctl_measurement *m, ctl_output *out);

/* The robot this build is for (crawler_robot.h): its parameters with the default timing
 * (50 Hz, T = 8 s, a 10 s episode, the linear law, feed-forward on), and their fingerprint,
 * which the Python side compares with the RobotParams it simulates. */
void ctl_robot_params(ctl_params *p);
const char *ctl_robot_id(void);

/* sizeof(ctl_real): 4 or 8, for a caller that loads the library at run time. */
int ctl_real_size(void);
int ctl_abi_version(void);
int ctl_controller_size(void); /* sizeof(ctl_controller) */
int ctl_params_size(void);     /* sizeof(ctl_params) */


/* ---------------------------------------------------------------------------------------
 * Gait block: the stage sequencer of the cyclic gaits and the goal-seeking gait's decisions
 * (controllers/gait/catalogue.py), one stage at a time from the measured chain.
 * ------------------------------------------------------------------------------------- */

/* The chain at the start of a stage: O1, lengths (> 0), absolute angles. */
typedef struct ctl_chain {
    ctl_real o1_m[2];
    ctl_real l_m[3];
    ctl_real phi_rad[3];
} ctl_chain;

/* What every gait needs to know about the robot and the timing (GaitSettings). */
typedef struct ctl_gait_settings {
    ctl_real l_min_m[3], l_max_m[3]; /* the linear drives' absolute limits, 0 < min <= max */
    ctl_real stage_time_s;     /* T of every stage's motion, in [0.05, 600] */
    ctl_real settle_s;         /* held at each stage's target before the pads switch, [0, 60] */
    ctl_real margin_m;         /* room kept from the length limits, >= 0 */
    ctl_real turn_rate_rad_s;  /* a step's swing lasts at least |dpsi| / this, > 0 */
    ctl_real body_length_m;    /* BL = sum l_i^0, > 0 */
    int law;                   /* CTL_LAW_* of every stage (the gaits use CTL_LAW_QUINTIC) */
} ctl_gait_settings;

/* Kinds of stage. */
enum {
    CTL_KIND_REACH_AHEAD = 0, /* tail fixed, extend along the heading (inchworm forward) */
    CTL_KIND_PULL_AHEAD = 1,  /* head fixed, retract: the tail follows */
    CTL_KIND_REACH_BACK = 2,  /* head fixed, extend backwards (inchworm backward) */
    CTL_KIND_PULL_BACK = 3,   /* tail fixed, retract: the head follows */
    CTL_KIND_SWING = 4,       /* a step's first stage: O2, O3 fixed, O1 and O4 to the new pose */
    CTL_KIND_MIDDLE = 5       /* a step's second stage: O1, O4 fixed, O2, O3 onto their line */
};
/* What a goal-seeking gait's step is for (the stage names of the Python gait block). */
enum {
    CTL_PURPOSE_GAIT = 0,         /* the cyclic gait's own step / inchworm half */
    CTL_PURPOSE_TURN_TOWARDS = 1, /* "turn towards the goal" */
    CTL_PURPOSE_TURN_HEADING = 2, /* "turn to the goal's heading" */
    CTL_PURPOSE_STEP_ONTO = 3     /* "step onto the goal" */
};

/* One stage of a gait. */
typedef struct ctl_gait_stage {
    int fixed[4];              /* 1: O_k on its f_max pad (eq. 2) */
    ctl_real phi_target_rad[3];
    ctl_real l_target_m[3];
    ctl_real duration_s;       /* T of the motion */
    ctl_real settle_s;
    int kind;                  /* CTL_KIND_* */
    int purpose;               /* CTL_PURPOSE_* */
    int smaller;               /* times the step was replaced by a quarter of it (instead_of) */
    ctl_real fraction;         /* the fraction of the gait's step taken (largest_step), else 1 */
} ctl_gait_stage;

enum { CTL_GAIT_INCHWORM = 0, CTL_GAIT_STEPPER = 1, CTL_GAIT_GOTO = 2 };

/* The goal-seeking gait's thresholds (Goto); ctl_goto_defaults gives the Python defaults. */
typedef struct ctl_goto_params {
    ctl_real tol_bl;       /* done within tol_bl * BL ... , in (0, 1] */
    ctl_real tol_rad;      /* ... and tol_rad of the goal's heading, in (0, pi] */
    ctl_real approach_m;   /* farther than this: turn towards the goal and crawl, > 0 */
    ctl_real aim_rad;      /* crawl when the goal lies within this of the heading, [0, pi] */
    ctl_real max_turn_rad; /* largest turn of one step, in (0, pi] */
    long max_stages;       /* stage index at which the gait gives up, >= 1 */
    int reverse;           /* 1: crawl backward (tail towards the goal) where that turns less */
    ctl_real recenter_below; /* links off mid-stroke go back to it before a step of which less
                              * than this share fits (0: only when none fits), in [0, 1] */
} ctl_goto_params;

/* A gait and what it remembers between stages (caller-owned). */
typedef struct ctl_gait {
    ctl_gait_settings s;
    int type;                  /* CTL_GAIT_* */
    int forward;               /* inchworm: 1 forward, 0 backward */
    long cycles;               /* inchworm, stepper: cycles of two stages, in [1, 100000] */
    ctl_real stroke;           /* inchworm: fraction of the stroke used, in (0, 1] */
    ctl_real dx_m, dy_m, dpsi_rad; /* stepper: the step in the robot's frame */
    ctl_goto_params go;        /* goto */
    ctl_real goal[3];          /* goto: x [m], y [m], heading [rad] in the chain's frame */
    int has_pending;           /* a step's or a crawl cycle's second half is due */
    ctl_gait_stage pending;
    long replans;              /* goto: decisions taken */
} ctl_gait;

/* Goto: the turning of the way to the goal forward (or backward): |aim| + |dpsi - aim|. */
ctl_real ctl_goto_turning_rad(ctl_real bearing_rad, ctl_real dpsi_rad, int forward);
/* Check the settings (CTL_E_NULL, CTL_E_NONFINITE, CTL_E_PARAM, CTL_E_LAW). */
ctl_status ctl_gait_settings_check(const ctl_gait_settings *s);
/* Inchworm: reach and pull `cycles` times. */
ctl_status ctl_gait_init_inchworm(ctl_gait *g, const ctl_gait_settings *s, int forward,
                                  long cycles, ctl_real stroke);
/* Stepper: `cycles` equal steps (dx, dy in the robot's frame, dpsi), each scaled to the
 * largest fraction whose swing keeps links 1 and 3 within their limits. */
ctl_status ctl_gait_init_stepper(ctl_gait *g, const ctl_gait_settings *s, ctl_real dx_m,
                                 ctl_real dy_m, ctl_real dpsi_rad, long cycles);
/* Goto: NULL go for ctl_goto_defaults. The goal is set by ctl_gait_set_goal. */
void ctl_goto_defaults(ctl_goto_params *go);
ctl_status ctl_gait_init_goto(ctl_gait *g, const ctl_gait_settings *s, const ctl_goto_params *go);
ctl_status ctl_gait_set_goal(ctl_gait *g, const ctl_real goal[3]);

/* The index-th stage (0, 1, ...) from the measured start; *done = 1 (stage untouched) when
 * the gait is over. CTL_E_NULL, CTL_E_NONFINITE, CTL_E_PARAM (a length <= 0). */
ctl_status ctl_gait_next(ctl_gait *g, long index, const ctl_chain *start, ctl_gait_stage *stage,
                         int *done);
/* Another stage for one the message module refused; *none = 1 when the gait has none (every
 * gait but goto, and goto for a stage other than a step's swing). */
ctl_status ctl_gait_instead_of(ctl_gait *g, const ctl_gait_stage *refused,
                               const ctl_chain *start, ctl_gait_stage *stage, int *none);
/* Goto: the goal in the robot's frame (dx, dy [m], dpsi [rad] in (-pi, pi]), and reached. */
void ctl_gait_goal_error(const ctl_gait *g, const ctl_chain *start, ctl_real err[3]);
int ctl_gait_reached(const ctl_gait *g, const ctl_chain *start);
/* The anchored pair of the corrector from the fixed supports (anchors_of); CTL_E_ANCHORS
 * when none is fixed. */
ctl_status ctl_gait_anchors(const int fixed[4], int *a, int *b);
/* The largest fraction in (0, 1] of the step (1/64 resolution) whose swing keeps links 1 and 3
 * within [l_min + margin, l_max - margin]; 0 if none. */
ctl_real ctl_gait_largest_step(const ctl_gait_settings *s, const ctl_chain *start,
                               ctl_real dx_m, ctl_real dy_m, ctl_real dpsi_rad);
/* lengths changed by equal amounts within [lo, hi] to add up to total (fit_lengths). */
void ctl_gait_fit_lengths(const ctl_real lengths[3], ctl_real total, const ctl_real lo[3],
                          const ctl_real hi[3], ctl_real out[3]);

/* ---------------------------------------------------------------------------------------
 * The gait controller (CrawlerLocomotion, CrawlerGoal): at each stage boundary the gait
 * chooses the next stage from the measured chain (O1 at the origin), the corrector plans it
 * with the anchored pair its fixed supports define, a refused stage ("motion impossible":
 * the task does not close, a singular position, a rotary drive's range) goes back to the
 * gait (at most CTL_GAIT_MAX_REFUSALS times); during the stage the link control block
 * tracks it (eq. 41, with the disturbance observer if on), the pads hold the stage's modes,
 * and after duration_s the target is held for settle_s.
 * ------------------------------------------------------------------------------------- */
#define CTL_GAIT_MAX_REFUSALS 5

typedef struct ctl_gait_params {
    ctl_params ctl;            /* robot, gains, dt_s (maneuver_time_s, episode_time_s, law and
                                * eps_phi_rad are not used) */
    ctl_real dl_max_m[3], dl_min_m[3]; /* the drives' setpoint range about l0, within stroke */
    int observer;              /* 1: subtract the disturbance observer's f_ext estimate */
    ctl_real observer_time_s;  /* its low-pass time constant, in (0, 10] */
    ctl_real force_limit[5];   /* the servos' force / torque limits (its servo model), > 0 */
} ctl_gait_params;

/* Why a stage was refused. */
enum { CTL_REFUSED_TASK = 1,     /* ctl_task_init refused the stage (status in `status`) */
       CTL_REFUSED_SINGULAR = 2, /* a singular position at tau (message module) */
       CTL_REFUSED_HINGE = 3     /* a rotary drive would leave its range */ };

typedef struct ctl_gait_refusal {
    ctl_gait_stage stage;
    int reason;                /* CTL_REFUSED_* */
    int status;                /* the ctl_status of CTL_REFUSED_TASK */
    ctl_real tau;              /* the first singular sample of CTL_REFUSED_SINGULAR */
} ctl_gait_refusal;

typedef struct ctl_gait_output {
    ctl_real setpoint[5];      /* as ctl_output */
    ctl_real action[5];
    int support_fixed[4];      /* the stage's modes; all fixed once the gait is over */
    int new_stage;             /* 1 on the step that began a stage or ended the gait */
    long stage_index;          /* stages begun so far */
    ctl_gait_stage stage;      /* the stage running (valid when stage_index > 0) */
    long stage_steps;          /* its control steps: round((duration + settle) / dt) */
    int refused;               /* on new_stage: stages refused before it (refusals[0..]) */
    ctl_gait_refusal refusals[CTL_GAIT_MAX_REFUSALS];
    int done;                  /* the gait is over: the chain held where it was */
    int stopped;               /* it ended at a refused stage */
    long replans;              /* goto: decisions taken so far */
} ctl_gait_output;

typedef struct ctl_gait_controller {
    ctl_gait_params gp;
    ctl_controller track;      /* the link control block on the current stage's references */
    ctl_gait gait;
    ctl_gait_stage stage;
    long index, steps, stage_end; /* stages begun, control steps taken, end of this stage */
    int done, stopped;
    ctl_real alpha;            /* the observer's low-pass step dt / (tau + dt) */
    ctl_real f_hat[5];         /* its estimate, reset with every stage */
    ctl_real prev_rate[5], prev_w1, prev_u[5];
    int have_prev;
} ctl_gait_controller;

/* Check the parameters and the gait, reset the controller (a new episode). CTL_E_NULL,
 * CTL_E_NONFINITE, CTL_E_PARAM, CTL_E_LAW. */
ctl_status ctl_gait_controller_init(ctl_gait_controller *gc, const ctl_gait_params *gp,
                                    const ctl_gait *gait);
/* One control step. goal: the goal in the robot's frame (x, y [m] from the pose, heading
 * [rad] relative to the robot's), read at every stage boundary by a goal-seeking gait (NULL
 * for the others). CTL_E_NULL, CTL_E_NONFINITE, CTL_E_LENGTH (as ctl_step). */
ctl_status ctl_gait_controller_step(ctl_gait_controller *gc, const ctl_measurement *m,
                                    const ctl_real *goal, ctl_gait_output *out);
/* The robot's ctl_gait_params (crawler_robot.h): the drives' range and force limits, the
 * observer on with 0.2 s, 50 Hz. */
void ctl_gait_robot_params(ctl_gait_params *gp);
/* The robot's gait settings: its drives' limits l0 - dl_min .. l0 + dl_max, 1.3 s stages,
 * 0.2 s settle, 0.5 mm margin, 0.3 rad/s turns, BL = sum l0, the quintic law. */
void ctl_gait_robot_settings(ctl_gait_settings *s);
int ctl_gait_controller_size(void); /* sizeof(ctl_gait_controller) */
int ctl_gait_params_size(void);     /* sizeof(ctl_gait_params) */
int ctl_gait_size(void);            /* sizeof(ctl_gait) */
int ctl_gait_output_size(void);     /* sizeof(ctl_gait_output) */

#ifdef __cplusplus
}
#endif
#endif /* CRAWLER_CTL_H */
