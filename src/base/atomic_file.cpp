#include "base/atomic_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <unistd.h>

#include "base/error.h"

namespace polyopt {

void write_file_atomically(const std::string& path, const std::string& bytes) {
  const std::string temporary = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::remove(temporary.c_str());
      throw Error(path, "write failed (disk full?)");
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(temporary.c_str());
    throw Error(path, "cannot replace the file: " + reason);
  }
}

namespace {
// Temporaries of the open AtomicOutputs, as fixed buffers so a signal handler can unlink them.
constexpr int kMaxPending = 8;
char g_pending[kMaxPending][4096];
volatile int g_pending_used[kMaxPending];

int register_pending(const std::string& path) {
  for (int i = 0; i < kMaxPending; ++i) {
    if (g_pending_used[i]) continue;
    std::snprintf(g_pending[i], sizeof g_pending[i], "%s", path.c_str());
    g_pending_used[i] = 1;
    return i;
  }
  return -1;
}
void unregister_pending(const std::string& path) {
  for (int i = 0; i < kMaxPending; ++i)
    if (g_pending_used[i] && path == g_pending[i]) g_pending_used[i] = 0;
}
}  // namespace

void remove_pending_outputs() {
  for (int i = 0; i < kMaxPending; ++i)
    if (g_pending_used[i]) ::unlink(g_pending[i]);
}

AtomicOutput::AtomicOutput(std::string path)
    : path_(std::move(path)), temporary_(path_ + ".tmp." + std::to_string(::getpid())) {
  register_pending(temporary_);
  out_.open(temporary_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    unregister_pending(temporary_);
    throw Error(path_, std::string("cannot write: ") + std::strerror(errno));
  }
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    out_.close();
    std::remove(temporary_.c_str());
  }
  unregister_pending(temporary_);
}

void AtomicOutput::commit() {
  out_.flush();
  if (!out_) throw Error(path_, "write failed (disk full?)");
  out_.close();
  if (std::rename(temporary_.c_str(), path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    throw Error(path_, "cannot replace the file: " + reason);
  }
  committed_ = true;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(path, "read failed");
  return text.str();
}

std::string read_input(const std::string& path) {
  if (path != "-") return read_file(path);
  std::ostringstream text;
  text << std::cin.rdbuf();
  if (std::cin.bad()) throw Error("<stdin>", "read failed");
  return text.str();
}

std::string input_name(const std::string& path) { return path == "-" ? "<stdin>" : path; }

}  // namespace polyopt
