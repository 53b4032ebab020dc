/* TwoLinkArm: identifiers, value references and defaults shared by the model and both FMI wrappers. */
#ifndef TWOLINKARM_CONFIG_H
#define TWOLINKARM_CONFIG_H

#define MODEL_IDENTIFIER TwoLinkArm
#define MODEL_IDENTIFIER_STRING "TwoLinkArm"
#define MODEL_FUNCTION_PREFIX TwoLinkArm_ /* of the FMI 3 names when linked statically */
/* Must equal the guid / instantiationToken of both model descriptions (build.py fills them in from here). */
#define INSTANTIATION_TOKEN "{6f3e1c2a-7b41-4d0e-9a5c-2b8d4e7f1a90}"

/* Value references: the independent time, then the order of contracts.md section 1. */
typedef enum {
    VR_time = 0,                                                   /* independent */
    VR_tau1, VR_tau2, VR_d_ext1, VR_d_ext2,                    /* inputs */
    VR_q1, VR_q2, VR_dq1, VR_dq2, VR_ddq1, VR_ddq2,                 /* outputs */
    VR_tau_f1, VR_tau_f2, VR_tau_d1, VR_tau_d2,
    VR_m1, VR_m2, VR_l1, VR_l2, VR_lc1, VR_lc2, VR_I1, VR_I2, VR_g, /* parameters */
    VR_m_load,
    VR_fv1, VR_fv2, VR_fc1, VR_fc2, VR_fs1, VR_fs2, VR_v_s, VR_v_t,
    VR_d_c1, VR_d_a1, VR_d_w1, VR_d_b1, VR_d_v1,
    VR_d_c2, VR_d_a2, VR_d_w2, VR_d_b2, VR_d_v2,
    VR_q1_start, VR_q2_start, VR_dq1_start, VR_dq2_start,
    VR_h_max,
    VR_COUNT /* one past the last value reference */
} ValueReference;

/* Table II of the paper, reading.md section 1. */
#define DEFAULT_m1 10.0
#define DEFAULT_m2 5.0
#define DEFAULT_l1 1.0
#define DEFAULT_l2 1.0
#define DEFAULT_lc1 0.5
#define DEFAULT_lc2 0.5
#define DEFAULT_I1 (10.0 / 12.0)
#define DEFAULT_I2 (5.0 / 12.0)
#define DEFAULT_g 9.81
#define DEFAULT_v_s 0.01
#define DEFAULT_v_t 1e-3
#define DEFAULT_h_max 1e-4

#endif
