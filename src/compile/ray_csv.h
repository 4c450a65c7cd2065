// Ray files: CSV with the header `x,y,dx,dy` and optionally `lambda_nm` (positions in mm on the
// plane z = 0 through the first vertex, direction cosines). Read a row at a time, so files of
// any size stream through in bounded memory.
#pragma once

#include <istream>
#include <ostream>
#include <string>

#include "optics/tracer.h"

namespace polyopt {

class RayCsvReader {
 public:
  /// `where` names the input in messages ("rays.csv"); `default_lambda_nm` is used when the file
  /// has no lambda_nm column (a row of such a file is an error when it is not > 0).
  RayCsvReader(std::istream& in, std::string where, double default_lambda_nm);
  /// Reads the next ray; false at the end. Throws Error "file:line: what" on a bad row.
  bool next(RayIn& ray);
  bool has_wavelength() const { return has_lambda_; }
  /// The line of the row last read (1 is the header).
  long line() const { return line_; }

 private:
  std::istream& in_;
  std::string where_;
  double default_lambda_;
  bool has_lambda_ = false;
  long line_ = 0;
};

/// Writes the header `x,y,dx,dy,transmittance,valid`.
void write_result_header(std::ostream& out);
/// One row; a blocked ray keeps its row with nan in the other fields and valid = 0.
void write_result_row(std::ostream& out, const TraceResult& r);

}  // namespace polyopt
