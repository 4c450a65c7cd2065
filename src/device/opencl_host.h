// A small RAII layer over the OpenCL 1.2 C API (through the ICD loader).
//
// Every OpenCL error becomes a polyopt::Error naming the call and the error code
// ("clBuildProgram: CL_BUILD_PROGRAM_FAILURE (-11)"); a failed build carries the build log.
// Nothing waits unboundedly: every command is waited for by polling its event against a deadline
// (OpenCLContext::timeout(), 120 s by default), after which an Error is thrown.
// Built programs are cached per (source, options) in the context, so a kernel is built once.
// Transfers and kernels are timed with event profiling, builds with a wall clock.
// An OpenCLContext is not thread-safe: use one per thread.
#pragma once

#include <CL/cl.h>

#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace polyopt {

/// One OpenCL device, as found by list_devices().
struct DeviceInfo {
  int platform = 0, device = 0;  ///< indices, as accepted by the "P:D" selector
  std::string platform_name, device_name;
  std::string type;               ///< "CPU", "GPU", "accelerator", "default" or "custom"
  bool fp64 = false;              ///< double precision available (cl_khr_fp64)
  std::string to_string() const;  ///< "0:0 pthread-... (CPU, Portable Computing Language, fp64)"
};

/// All devices of all platforms; empty (not an error) when no OpenCL platform is installed.
std::vector<DeviceInfo> list_devices();

/// The symbolic name of an OpenCL error code ("CL_OUT_OF_RESOURCES"), or "unknown OpenCL error".
const char* cl_error_name(cl_int code);

/// Throws Error("opencl", "<call>: <name> (<code>)") unless `code` is CL_SUCCESS.
void check_cl(cl_int code, const char* call);

/// Times of the phases of device work, in milliseconds.
struct DeviceTimings {
  double build_ms = 0;     ///< program builds (0 when the program came from the cache)
  double upload_ms = 0;    ///< host -> device transfers (event profiling)
  double kernel_ms = 0;    ///< kernel execution (event profiling)
  double download_ms = 0;  ///< device -> host transfers (event profiling)
  double total_ms() const { return build_ms + upload_ms + kernel_ms + download_ms; }
  DeviceTimings& operator+=(const DeviceTimings& other);
};

/// An OpenCL memory object; moves, releases on destruction.
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(cl_mem mem, std::size_t bytes) : mem_(mem), bytes_(bytes) {}
  DeviceBuffer(DeviceBuffer&& other) noexcept { *this = std::move(other); }
  DeviceBuffer& operator=(DeviceBuffer&& other) noexcept;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer();

  cl_mem get() const { return mem_; }
  std::size_t bytes() const { return bytes_; }

 private:
  cl_mem mem_ = nullptr;
  std::size_t bytes_ = 0;
};

/// A kernel of a built program; moves, releases on destruction.
class Kernel {
 public:
  Kernel() = default;
  Kernel(cl_kernel kernel, std::string name, double build_ms)
      : kernel_(kernel), name_(std::move(name)), build_ms_(build_ms) {}
  Kernel(Kernel&& other) noexcept { *this = std::move(other); }
  Kernel& operator=(Kernel&& other) noexcept;
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;
  ~Kernel();

  /// Binds a buffer or a scalar (int, float, double, ... exactly the type the kernel declares).
  void set_arg(unsigned index, const DeviceBuffer& buffer);
  template <class T>
  void set_arg(unsigned index, const T& value) {
    static_assert(std::is_arithmetic_v<T>, "kernel scalars are numbers; buffers are DeviceBuffer");
    set_arg_bytes(index, sizeof(T), &value);
  }
  /// Binds all arguments in order.
  template <class... Args>
  void set_args(const Args&... args) {
    unsigned index = 0;
    (set_arg(index++, args), ...);
  }

  cl_kernel get() const { return kernel_; }
  const std::string& name() const { return name_; }
  /// Time spent building its program when the kernel was made (0 when the program was cached).
  double build_ms() const { return build_ms_; }

 private:
  void set_arg_bytes(unsigned index, std::size_t size, const void* value);
  cl_kernel kernel_ = nullptr;
  std::string name_;
  double build_ms_ = 0;
};

/// One device with its context and in-order, profiling command queue.
class OpenCLContext {
 public:
  /// `selector`: "" = the first CPU device of the Portable Computing Language (PoCL) platform,
  /// else the first device; "P:D" = platform and device indices; otherwise a case-insensitive
  /// substring of the device or platform name. Throws Error listing the devices when none fits.
  explicit OpenCLContext(const std::string& selector = "");
  ~OpenCLContext();
  OpenCLContext(const OpenCLContext&) = delete;
  OpenCLContext& operator=(const OpenCLContext&) = delete;

  const DeviceInfo& info() const { return info_; }
  cl_context context() const { return context_; }
  cl_command_queue queue() const { return queue_; }

  /// The longest a single command may take before an Error is thrown.
  std::chrono::milliseconds timeout() const { return timeout_; }
  void set_timeout(std::chrono::milliseconds timeout) { timeout_ = timeout; }

  /// Builds `source` with `options` (once per pair: later calls return the cached program) and
  /// returns its kernel `name`. A failed build throws Error with the build log.
  Kernel kernel(std::string_view source, const std::string& options, const std::string& name);
  /// Number of distinct programs built so far.
  std::size_t programs_built() const { return programs_.size(); }

  /// An uninitialised buffer of `bytes` (at least 1 byte is allocated).
  DeviceBuffer create_buffer(std::size_t bytes, cl_mem_flags flags = CL_MEM_READ_WRITE);
  /// A read-only buffer holding `bytes` from `data`; adds the transfer time to `timings`.
  DeviceBuffer upload(const void* data, std::size_t bytes, DeviceTimings* timings = nullptr);
  template <class T>
  DeviceBuffer upload(const std::vector<T>& data, DeviceTimings* timings = nullptr) {
    return upload(data.data(), data.size() * sizeof(T), timings);
  }
  /// Host -> device, device -> host; each returns the transfer time in ms.
  double write(const DeviceBuffer& buffer, const void* data, std::size_t bytes);
  double read(const DeviceBuffer& buffer, void* data, std::size_t bytes);
  template <class T>
  std::vector<T> read(const DeviceBuffer& buffer, std::size_t count, DeviceTimings* timings = nullptr) {
    std::vector<T> out(count);
    const double ms = read(buffer, out.data(), count * sizeof(T));
    if (timings) timings->download_ms += ms;
    return out;
  }

  /// Runs `kernel` over a 1-D range of `global_size` work items (`local_size` 0 = let the
  /// implementation choose) and waits for it; returns the kernel time in ms.
  double run(const Kernel& kernel, std::size_t global_size, std::size_t local_size = 0);

 private:
  // Waits for `event` (and releases it) with the deadline; returns its profiled duration in ms.
  double wait(cl_event event, const char* what);

  DeviceInfo info_;
  cl_device_id device_ = nullptr;
  cl_context context_ = nullptr;
  cl_command_queue queue_ = nullptr;
  std::chrono::milliseconds timeout_{120000};
  std::map<std::pair<std::string, std::string>, cl_program> programs_;  // (options, source)
};

}  // namespace polyopt
