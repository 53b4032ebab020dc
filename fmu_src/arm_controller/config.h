/* ArmController: identifiers shared by the model and both FMI wrappers. */
#ifndef ARM_CONTROLLER_CONFIG_H
#define ARM_CONTROLLER_CONFIG_H

#define MODEL_IDENTIFIER ArmController
#define MODEL_IDENTIFIER_STRING "ArmController"
#define MODEL_FUNCTION_PREFIX ArmController_ /* of the FMI 3 names when linked statically */
/* Must equal the guid / instantiationToken of both model descriptions (the build reads it from here). */
#define INSTANTIATION_TOKEN "{3c2b7d1e-5a94-4f0b-8e61-d2a7c9f40b35}"
/* The law, the form of its robust term, the friction gain and the trajectory are named by strings. */
#define HAS_STRING_VARIABLES

#endif
