// Writing output files so that no half-written file is ever left behind: the content goes to a
// temporary file beside the target, which is renamed over the target only once it is complete.
#pragma once

#include <string>

namespace polyopt {

/// Writes `bytes` to `path` atomically (temporary file + rename). Throws Error naming the path.
void write_file_atomically(const std::string& path, const std::string& bytes);

/// Reads a whole file; throws Error naming the path when it cannot be read.
std::string read_file(const std::string& path);

/// read_file, except that "-" reads standard input (the Unix convention for an input file).
std::string read_input(const std::string& path);

/// How `path` is named in messages: "<stdin>" for "-".
std::string input_name(const std::string& path);

}  // namespace polyopt

#include <fstream>

namespace polyopt {

/// A file written in pieces (streamed output) that appears under its name only when commit() is
/// called; until then it is a temporary file beside the target, removed by the destructor or
/// by remove_pending_outputs() (called from a signal handler path on interruption).
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string path);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  std::ostream& stream() { return out_; }
  void commit();

 private:
  std::string path_, temporary_;
  std::ofstream out_;
  bool committed_ = false;
};

/// Removes every temporary file of an AtomicOutput that is still open (async-signal-safe).
void remove_pending_outputs();

}  // namespace polyopt
