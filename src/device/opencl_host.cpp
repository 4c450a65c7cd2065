#include "device/opencl_host.h"

#include <algorithm>
#include <cctype>
#include <thread>

#include "base/error.h"

namespace polyopt {

namespace {

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return text;
}

std::string platform_string(cl_platform_id platform, cl_platform_info what) {
  std::size_t size = 0;
  check_cl(clGetPlatformInfo(platform, what, 0, nullptr, &size), "clGetPlatformInfo");
  std::string text(size, '\0');
  check_cl(clGetPlatformInfo(platform, what, size, text.data(), nullptr), "clGetPlatformInfo");
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return text;
}

std::string device_string(cl_device_id device, cl_device_info what) {
  std::size_t size = 0;
  check_cl(clGetDeviceInfo(device, what, 0, nullptr, &size), "clGetDeviceInfo");
  std::string text(size, '\0');
  check_cl(clGetDeviceInfo(device, what, size, text.data(), nullptr), "clGetDeviceInfo");
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return text;
}

std::vector<cl_platform_id> platforms() {
  cl_uint count = 0;
  const cl_int code = clGetPlatformIDs(0, nullptr, &count);
  // The ICD loader reports "no platform" as an error; for us it is an empty list.
  if (code == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || count == 0) return {};
  check_cl(code, "clGetPlatformIDs");
  std::vector<cl_platform_id> ids(count);
  check_cl(clGetPlatformIDs(count, ids.data(), nullptr), "clGetPlatformIDs");
  return ids;
}

std::vector<cl_device_id> devices(cl_platform_id platform) {
  cl_uint count = 0;
  const cl_int code = clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 0, nullptr, &count);
  if (code == CL_DEVICE_NOT_FOUND || count == 0) return {};
  check_cl(code, "clGetDeviceIDs");
  std::vector<cl_device_id> ids(count);
  check_cl(clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, count, ids.data(), nullptr), "clGetDeviceIDs");
  return ids;
}

DeviceInfo describe(int platform_index, cl_platform_id platform, int device_index, cl_device_id device) {
  DeviceInfo info;
  info.platform = platform_index;
  info.device = device_index;
  info.platform_name = platform_string(platform, CL_PLATFORM_NAME);
  info.device_name = device_string(device, CL_DEVICE_NAME);
  cl_device_type type = 0;
  check_cl(clGetDeviceInfo(device, CL_DEVICE_TYPE, sizeof(type), &type, nullptr), "clGetDeviceInfo");
  info.type = (type & CL_DEVICE_TYPE_CPU)           ? "CPU"
              : (type & CL_DEVICE_TYPE_GPU)         ? "GPU"
              : (type & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
              : (type & CL_DEVICE_TYPE_DEFAULT)     ? "default"
                                                    : "custom";
  // fp64: the 1.2 extension string, or a non-empty double capability set (core since 1.2).
  const std::string extensions = " " + device_string(device, CL_DEVICE_EXTENSIONS) + " ";
  cl_device_fp_config fp64_config = 0;
  const cl_int code = clGetDeviceInfo(device, CL_DEVICE_DOUBLE_FP_CONFIG, sizeof(fp64_config), &fp64_config, nullptr);
  info.fp64 = extensions.find(" cl_khr_fp64 ") != std::string::npos || (code == CL_SUCCESS && fp64_config != 0);
  return info;
}

bool is_pocl(const DeviceInfo& info) {
  const std::string name = lower(info.platform_name);
  return name.find("portable computing language") != std::string::npos || name.find("pocl") != std::string::npos;
}

std::string device_list(const std::vector<DeviceInfo>& all) {
  if (all.empty()) return "no OpenCL device is installed";
  std::string text = "available devices:";
  for (const auto& info : all) text += "\n  " + info.to_string();
  return text;
}

// The device a selector names (see OpenCLContext); throws Error listing the devices otherwise.
DeviceInfo select_device(const std::string& selector, const std::vector<DeviceInfo>& all) {
  if (all.empty()) throw Error("opencl", "no OpenCL platform or device found (is an ICD such as PoCL installed?)");
  if (selector.empty()) {
    for (const auto& info : all)
      if (is_pocl(info) && info.type == "CPU") return info;
    return all.front();
  }
  // "P:D": both parts decimal.
  const auto colon = selector.find(':');
  const auto digits = [](const std::string& text) {
    return !text.empty() && std::all_of(text.begin(), text.end(), [](unsigned char ch) { return std::isdigit(ch); });
  };
  if (colon != std::string::npos && digits(selector.substr(0, colon)) && digits(selector.substr(colon + 1))) {
    const int p = std::stoi(selector.substr(0, colon)), d = std::stoi(selector.substr(colon + 1));
    for (const auto& info : all)
      if (info.platform == p && info.device == d) return info;
    throw Error("opencl", "no device " + selector + " (platform:device); " + device_list(all));
  }
  const std::string needle = lower(selector);
  for (const auto& info : all)
    if (lower(info.device_name).find(needle) != std::string::npos) return info;
  for (const auto& info : all)
    if (lower(info.platform_name).find(needle) != std::string::npos) return info;
  throw Error("opencl", "no device matches \"" + selector + "\"; " + device_list(all));
}

std::string seconds(std::chrono::milliseconds duration) {
  const auto ms = duration.count();
  return std::to_string(ms / 1000) + (ms % 1000 ? "." + std::to_string(1000 + ms % 1000).substr(1) : "");
}

double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

const char* cl_error_name(cl_int code) {
  switch (code) {
    case 0: return "CL_SUCCESS";
    case -1: return "CL_DEVICE_NOT_FOUND";
    case -2: return "CL_DEVICE_NOT_AVAILABLE";
    case -3: return "CL_COMPILER_NOT_AVAILABLE";
    case -4: return "CL_MEM_OBJECT_ALLOCATION_FAILURE";
    case -5: return "CL_OUT_OF_RESOURCES";
    case -6: return "CL_OUT_OF_HOST_MEMORY";
    case -7: return "CL_PROFILING_INFO_NOT_AVAILABLE";
    case -8: return "CL_MEM_COPY_OVERLAP";
    case -9: return "CL_IMAGE_FORMAT_MISMATCH";
    case -10: return "CL_IMAGE_FORMAT_NOT_SUPPORTED";
    case -11: return "CL_BUILD_PROGRAM_FAILURE";
    case -12: return "CL_MAP_FAILURE";
    case -13: return "CL_MISALIGNED_SUB_BUFFER_OFFSET";
    case -14: return "CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST";
    case -15: return "CL_COMPILE_PROGRAM_FAILURE";
    case -16: return "CL_LINKER_NOT_AVAILABLE";
    case -17: return "CL_LINK_PROGRAM_FAILURE";
    case -18: return "CL_DEVICE_PARTITION_FAILED";
    case -19: return "CL_KERNEL_ARG_INFO_NOT_AVAILABLE";
    case -30: return "CL_INVALID_VALUE";
    case -31: return "CL_INVALID_DEVICE_TYPE";
    case -32: return "CL_INVALID_PLATFORM";
    case -33: return "CL_INVALID_DEVICE";
    case -34: return "CL_INVALID_CONTEXT";
    case -35: return "CL_INVALID_QUEUE_PROPERTIES";
    case -36: return "CL_INVALID_COMMAND_QUEUE";
    case -37: return "CL_INVALID_HOST_PTR";
    case -38: return "CL_INVALID_MEM_OBJECT";
    case -39: return "CL_INVALID_IMAGE_FORMAT_DESCRIPTOR";
    case -40: return "CL_INVALID_IMAGE_SIZE";
    case -41: return "CL_INVALID_SAMPLER";
    case -42: return "CL_INVALID_BINARY";
    case -43: return "CL_INVALID_BUILD_OPTIONS";
    case -44: return "CL_INVALID_PROGRAM";
    case -45: return "CL_INVALID_PROGRAM_EXECUTABLE";
    case -46: return "CL_INVALID_KERNEL_NAME";
    case -47: return "CL_INVALID_KERNEL_DEFINITION";
    case -48: return "CL_INVALID_KERNEL";
    case -49: return "CL_INVALID_ARG_INDEX";
    case -50: return "CL_INVALID_ARG_VALUE";
    case -51: return "CL_INVALID_ARG_SIZE";
    case -52: return "CL_INVALID_KERNEL_ARGS";
    case -53: return "CL_INVALID_WORK_DIMENSION";
    case -54: return "CL_INVALID_WORK_GROUP_SIZE";
    case -55: return "CL_INVALID_WORK_ITEM_SIZE";
    case -56: return "CL_INVALID_GLOBAL_OFFSET";
    case -57: return "CL_INVALID_EVENT_WAIT_LIST";
    case -58: return "CL_INVALID_EVENT";
    case -59: return "CL_INVALID_OPERATION";
    case -60: return "CL_INVALID_GL_OBJECT";
    case -61: return "CL_INVALID_BUFFER_SIZE";
    case -62: return "CL_INVALID_MIP_LEVEL";
    case -63: return "CL_INVALID_GLOBAL_WORK_SIZE";
    case -64: return "CL_INVALID_PROPERTY";
    case -65: return "CL_INVALID_IMAGE_DESCRIPTOR";
    case -66: return "CL_INVALID_COMPILER_OPTIONS";
    case -67: return "CL_INVALID_LINKER_OPTIONS";
    case -68: return "CL_INVALID_DEVICE_PARTITION_COUNT";
    case -69: return "CL_INVALID_PIPE_SIZE";
    case -70: return "CL_INVALID_DEVICE_QUEUE";
    case -71: return "CL_INVALID_SPEC_ID";
    case -72: return "CL_MAX_SIZE_RESTRICTION_EXCEEDED";
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "unknown OpenCL error";
  }
}

void check_cl(cl_int code, const char* call) {
  if (code == CL_SUCCESS) return;
  throw Error("opencl", std::string(call) + ": " + cl_error_name(code) + " (" + std::to_string(code) + ")");
}

std::string DeviceInfo::to_string() const {
  return std::to_string(platform) + ":" + std::to_string(device) + " " + device_name + " (" + type + ", " +
         platform_name + (fp64 ? ", fp64" : ", no fp64") + ")";
}

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> all;
  const auto platform_ids = platforms();
  for (std::size_t p = 0; p < platform_ids.size(); ++p) {
    const auto device_ids = devices(platform_ids[p]);
    for (std::size_t d = 0; d < device_ids.size(); ++d)
      all.push_back(describe(static_cast<int>(p), platform_ids[p], static_cast<int>(d), device_ids[d]));
  }
  return all;
}

DeviceTimings& DeviceTimings::operator+=(const DeviceTimings& other) {
  build_ms += other.build_ms;
  upload_ms += other.upload_ms;
  kernel_ms += other.kernel_ms;
  download_ms += other.download_ms;
  return *this;
}

// ---- DeviceBuffer, Kernel -------------------------------------------------------------------

DeviceBuffer& DeviceBuffer::operator=(DeviceBuffer&& other) noexcept {
  if (this != &other) {
    if (mem_) clReleaseMemObject(mem_);
    mem_ = std::exchange(other.mem_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
  }
  return *this;
}

DeviceBuffer::~DeviceBuffer() {
  if (mem_) clReleaseMemObject(mem_);
}

Kernel& Kernel::operator=(Kernel&& other) noexcept {
  if (this != &other) {
    if (kernel_) clReleaseKernel(kernel_);
    kernel_ = std::exchange(other.kernel_, nullptr);
    name_ = std::move(other.name_);
    build_ms_ = other.build_ms_;
  }
  return *this;
}

Kernel::~Kernel() {
  if (kernel_) clReleaseKernel(kernel_);
}

void Kernel::set_arg(unsigned index, const DeviceBuffer& buffer) {
  const cl_mem mem = buffer.get();
  set_arg_bytes(index, sizeof(cl_mem), &mem);
}

void Kernel::set_arg_bytes(unsigned index, std::size_t size, const void* value) {
  const cl_int code = clSetKernelArg(kernel_, index, size, value);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clSetKernelArg(" + name_ + ", argument " + std::to_string(index) +
                              "): " + cl_error_name(code) + " (" + std::to_string(code) + ")");
}

// ---- OpenCLContext --------------------------------------------------------------------------

OpenCLContext::OpenCLContext(const std::string& selector) {
  info_ = select_device(selector, list_devices());
  const auto platform_ids = platforms();
  const cl_platform_id platform = platform_ids.at(static_cast<std::size_t>(info_.platform));
  device_ = devices(platform).at(static_cast<std::size_t>(info_.device));

  const cl_context_properties properties[] = {CL_CONTEXT_PLATFORM, reinterpret_cast<cl_context_properties>(platform),
                                              0};
  cl_int code = CL_SUCCESS;
  context_ = clCreateContext(properties, 1, &device_, nullptr, nullptr, &code);
  check_cl(code, "clCreateContext");
  // clCreateCommandQueue is the 1.2 entry point (deprecated, still exported, in 2.0+).
  queue_ = clCreateCommandQueue(context_, device_, CL_QUEUE_PROFILING_ENABLE, &code);
  if (code != CL_SUCCESS) {
    clReleaseContext(context_);
    check_cl(code, "clCreateCommandQueue");
  }
}

OpenCLContext::~OpenCLContext() {
  // No clFinish: after a timeout it could wait forever; the release calls do not block on it.
  for (auto& entry : programs_) clReleaseProgram(entry.second);
  if (queue_) clReleaseCommandQueue(queue_);
  if (context_) clReleaseContext(context_);
}

Kernel OpenCLContext::kernel(std::string_view source, const std::string& options, const std::string& name) {
  double build_ms = 0;
  auto key = std::make_pair(options, std::string(source));
  auto found = programs_.find(key);
  if (found == programs_.end()) {
    const auto start = std::chrono::steady_clock::now();
    const char* text = source.data();
    const std::size_t length = source.size();
    cl_int code = CL_SUCCESS;
    cl_program program = clCreateProgramWithSource(context_, 1, &text, &length, &code);
    check_cl(code, "clCreateProgramWithSource");
    code = clBuildProgram(program, 1, &device_, options.c_str(), nullptr, nullptr);
    if (code != CL_SUCCESS) {
      std::string log;
      std::size_t size = 0;
      if (clGetProgramBuildInfo(program, device_, CL_PROGRAM_BUILD_LOG, 0, nullptr, &size) == CL_SUCCESS) {
        log.resize(size);
        clGetProgramBuildInfo(program, device_, CL_PROGRAM_BUILD_LOG, size, log.data(), nullptr);
        while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
      }
      clReleaseProgram(program);
      throw Error("opencl", std::string("clBuildProgram: ") + cl_error_name(code) + " (" + std::to_string(code) +
                                ") building kernel " + name + " with options \"" + options + "\" on " +
                                info_.device_name + "; build log:\n" + log);
    }
    build_ms = elapsed_ms(start);
    found = programs_.emplace(std::move(key), program).first;
  }
  cl_int code = CL_SUCCESS;
  cl_kernel handle = clCreateKernel(found->second, name.c_str(), &code);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clCreateKernel(" + name + "): " + cl_error_name(code) + " (" + std::to_string(code) + ")");
  return Kernel(handle, name, build_ms);
}

DeviceBuffer OpenCLContext::create_buffer(std::size_t bytes, cl_mem_flags flags) {
  cl_int code = CL_SUCCESS;
  const std::size_t size = std::max<std::size_t>(bytes, 1);
  cl_mem mem = clCreateBuffer(context_, flags, size, nullptr, &code);
  check_cl(code, "clCreateBuffer");
  return DeviceBuffer(mem, bytes);
}

DeviceBuffer OpenCLContext::upload(const void* data, std::size_t bytes, DeviceTimings* timings) {
  DeviceBuffer buffer = create_buffer(bytes, CL_MEM_READ_ONLY);
  const double ms = write(buffer, data, bytes);
  if (timings) timings->upload_ms += ms;
  return buffer;
}

double OpenCLContext::write(const DeviceBuffer& buffer, const void* data, std::size_t bytes) {
  if (bytes == 0) return 0;
  cl_event event = nullptr;
  check_cl(clEnqueueWriteBuffer(queue_, buffer.get(), CL_FALSE, 0, bytes, data, 0, nullptr, &event),
           "clEnqueueWriteBuffer");
  return wait(event, "clEnqueueWriteBuffer");
}

double OpenCLContext::read(const DeviceBuffer& buffer, void* data, std::size_t bytes) {
  if (bytes == 0) return 0;
  cl_event event = nullptr;
  check_cl(clEnqueueReadBuffer(queue_, buffer.get(), CL_FALSE, 0, bytes, data, 0, nullptr, &event),
           "clEnqueueReadBuffer");
  return wait(event, "clEnqueueReadBuffer");
}

double OpenCLContext::run(const Kernel& kernel, std::size_t global_size, std::size_t local_size) {
  if (global_size == 0) return 0;
  cl_event event = nullptr;
  const cl_int code = clEnqueueNDRangeKernel(queue_, kernel.get(), 1, nullptr, &global_size,
                                             local_size ? &local_size : nullptr, 0, nullptr, &event);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clEnqueueNDRangeKernel(" + kernel.name() + "): " + cl_error_name(code) + " (" +
                              std::to_string(code) + ")");
  return wait(event, "kernel run");
}

double OpenCLContext::wait(cl_event event, const char* what) {
  // Release the event on every path out.
  struct Release {
    cl_event event;
    ~Release() { clReleaseEvent(event); }
  } release{event};

  check_cl(clFlush(queue_), "clFlush");
  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + timeout_;
  auto pause = std::chrono::microseconds(20);
  for (;;) {
    cl_int status = CL_QUEUED;
    check_cl(clGetEventInfo(event, CL_EVENT_COMMAND_EXECUTION_STATUS, sizeof(status), &status, nullptr),
             "clGetEventInfo");
    if (status == CL_COMPLETE) break;
    if (status < 0)
      throw Error("opencl", std::string(what) + " failed on " + info_.device_name + ": " + cl_error_name(status) +
                                " (" + std::to_string(status) + ")");
    if (std::chrono::steady_clock::now() > deadline)
      throw Error("opencl", std::string(what) + " did not finish within " + seconds(timeout_) + " s on " +
                                info_.device_name + " (the context should not be used further)");
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(5000));
  }
  cl_ulong begin = 0, end = 0;
  if (clGetEventProfilingInfo(event, CL_PROFILING_COMMAND_START, sizeof(begin), &begin, nullptr) == CL_SUCCESS &&
      clGetEventProfilingInfo(event, CL_PROFILING_COMMAND_END, sizeof(end), &end, nullptr) == CL_SUCCESS &&
      end >= begin)
    return static_cast<double>(end - begin) * 1e-6;
  return elapsed_ms(start);  // no profiling information: the wall time of the wait
}

}  // namespace polyopt
