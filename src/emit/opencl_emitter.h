// emit_opencl and its options now live with the other targets in emit/emitter.h.
#pragma once

#include "emit/emitter.h"
