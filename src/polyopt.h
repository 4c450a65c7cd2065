// polyopt: Polynomial Optics as a library. Include this one header; everything is in namespace
// polyopt. Layers, in the order data flows: poly -> optics -> compile -> emit -> device.
#pragma once

#include "base/error.h"
#include "poly/format.h"
#include "poly/series.h"
#include "poly/composition.h"
#include "poly/poly_term.h"
#include "poly/trunc_poly.h"
#include "poly/trunc_poly_system.h"
#include "optics/elements.h"
#include "optics/material.h"
#include "optics/paraxial.h"
#include "optics/surface.h"
#include "optics/tracer.h"
#include "compile/prescription.h"
#include "compile/compiler.h"
#include "compile/eval_plan.h"
#include "compile/evaluator.h"
#include "emit/blob.h"
#include "emit/emitter.h"
#include "device/c_target.h"
