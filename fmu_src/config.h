/* TwoLinkArm: identifiers shared by the model and both FMI wrappers, and the value references. */
#ifndef TWOLINKARM_CONFIG_H
#define TWOLINKARM_CONFIG_H

#define MODEL_IDENTIFIER TwoLinkArm
#define MODEL_IDENTIFIER_STRING "TwoLinkArm"
#define MODEL_FUNCTION_PREFIX TwoLinkArm_ /* of the FMI 3 names when linked statically */
/* Must equal the guid / instantiationToken of both model descriptions (build.py fills them in from here). */
#define INSTANTIATION_TOKEN "{6f3e1c2a-7b41-4d0e-9a5c-2b8d4e7f1a90}"

/* The model has continuous states (model.h's Model Exchange functions): both wrappers offer Model Exchange. */
#define HAS_MODEL_EXCHANGE

/* Some parameters are FMI 2 Integer / FMI 3 Int32 (model.h's model_get_integer, model_set_integer). */
#define HAS_INTEGER_VARIABLES

/* The outputs the controller reads are measured at each Co-Simulation communication point (model.h's model_measure). */
#define HAS_MEASUREMENT

/* Value references (VR_time ... VR_h_max, VR_COUNT), generated from fmu_src/variables.py. */
#include "variables.h"

#endif
