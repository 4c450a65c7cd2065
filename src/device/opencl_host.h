// polyopt's layer over OpenCL 1.2: the OpenCL C++ bindings (CL/opencl.hpp, Debian
// opencl-clhpp-headers) own the objects; this adds what they lack.
//
// Every OpenCL error becomes a polyopt::Error naming the call and the error code
// ("clBuildProgram: CL_BUILD_PROGRAM_FAILURE (-11)"); a failed build carries the build log.
// Nothing waits unboundedly: every command is waited for by polling its event against a deadline
// (OpenCLContext::timeout(), 120 s by default), after which an Error is thrown.
// Built programs are cached per (source, options) in the context, so a kernel is built once.
// Transfers and kernels are timed with event profiling, builds with a wall clock.
// An OpenCLContext is not thread-safe: use one per thread.
#pragma once

// The bindings for the OpenCL 1.2 API that PoCL and every ICD offer; errors come back as codes
// (no CL_HPP_ENABLE_EXCEPTIONS), which check_cl turns into polyopt::Error.
#ifndef CL_HPP_TARGET_OPENCL_VERSION
#define CL_HPP_TARGET_OPENCL_VERSION 120
#endif
#ifndef CL_HPP_MINIMUM_OPENCL_VERSION
#define CL_HPP_MINIMUM_OPENCL_VERSION 120
#endif
#include <CL/opencl.hpp>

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

/// An OpenCL memory object with its size; moves (the bindings release it).
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(cl::Buffer buffer, std::size_t bytes) : buffer_(std::move(buffer)), bytes_(bytes) {}
  DeviceBuffer(DeviceBuffer&&) noexcept = default;
  DeviceBuffer& operator=(DeviceBuffer&&) noexcept = default;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  const cl::Buffer& buffer() const { return buffer_; }
  cl_mem get() const { return buffer_(); }
  std::size_t bytes() const { return bytes_; }

 private:
  cl::Buffer buffer_;
  std::size_t bytes_ = 0;
};

/// A kernel of a built program, with its name for error messages; moves (the bindings release it).
class Kernel {
 public:
  Kernel() = default;
  Kernel(cl::Kernel kernel, std::string name, double build_ms)
      : kernel_(std::move(kernel)), name_(std::move(name)), build_ms_(build_ms) {}
  Kernel(Kernel&&) noexcept = default;
  Kernel& operator=(Kernel&&) noexcept = default;
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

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

  const cl::Kernel& kernel() const { return kernel_; }
  cl_kernel get() const { return kernel_(); }
  const std::string& name() const { return name_; }
  /// Time spent building its program when the kernel was made (0 when the program was cached).
  double build_ms() const { return build_ms_; }

 private:
  void set_arg_bytes(unsigned index, std::size_t size, const void* value);
  cl::Kernel kernel_;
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
  OpenCLContext(const OpenCLContext&) = delete;
  OpenCLContext& operator=(const OpenCLContext&) = delete;

  const DeviceInfo& info() const { return info_; }
  const cl::Context& context() const { return context_; }
  const cl::CommandQueue& queue() const { return queue_; }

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
  /// A write-only buffer of `bytes` for a kernel's results, filled with zeros first so that its
  /// pages are in memory before the kernel runs: a kernel timed on a fresh buffer would count
  /// the system's first-touch page faults (on PoCL's CPU device they were over half the time of
  /// a small system's lanes kernel). Adds the fill time to `timings` as a transfer.
  DeviceBuffer create_output_buffer(std::size_t bytes, DeviceTimings* timings = nullptr);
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
  // Waits for `event` with the deadline (the bindings' wait has none); returns its profiled
  // duration in ms.
  double wait(const cl::Event& event, const char* what);

  // Destroyed in reverse order: programs, then the queue, then the context. No clFinish on the
  // way out: after a timeout it could wait forever; releasing does not block on the work.
  DeviceInfo info_;
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  std::chrono::milliseconds timeout_{120000};
  std::map<std::pair<std::string, std::string>, cl::Program> programs_;  // (options, source)
};

}  // namespace polyopt
