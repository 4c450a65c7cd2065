// polyopt report: one self-contained HTML page (inline CSS and SVG, no script, nothing fetched)
// with what a user needs to judge a compiled lens: the prescription, its paraxial data, how the
// polynomials were made, their accuracy per field zone, and the plots.
#pragma once

#include <string>
#include <vector>

#include "compile/compiler.h"
#include "compile/ray_set.h"
#include "plot/plots.h"

namespace polyopt::plot {

struct ReportInput {
  const Lens* lens = nullptr;
  const CompiledLens* compiled = nullptr;
  Accuracy accuracy;
  std::string accuracy_source;  ///< how the accuracy was measured (e.g. "CPU, standard rays")
  std::vector<std::pair<const PlotKind*, Plot>> plots;
};

std::string html_report(const ReportInput& input);

}  // namespace polyopt::plot
