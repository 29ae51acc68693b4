/*
 * The controller's precision, chosen at compile time: double by default,
 * float with -DEXAMPLE_CONTROLLER_F32 (needs generated/fivebar/fivebar_f32.h).  The
 * plant simulation stays in double either way, so a float run measures only
 * what single precision costs the controller.
 */
#ifndef CONTROLLER_REAL_H
#define CONTROLLER_REAL_H

#if defined(EXAMPLE_CONTROLLER_F32)
#include "fivebar_f32.h"
typedef float ctrl_real;
#define controller_sliding_mode fivebar_sliding_mode_f32
#define CONTROLLER_PRECISION "f32"
/* A constant in the controller's precision (no double literal in a float build). */
#define CTRL_C(x) x##f
#else
#include "fivebar.h"
typedef double ctrl_real;
#define controller_sliding_mode fivebar_sliding_mode
#define CONTROLLER_PRECISION "f64"
#define CTRL_C(x) x
#endif

#endif /* CONTROLLER_REAL_H */
