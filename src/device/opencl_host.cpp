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

/// Drops the terminating NULs that some implementations count in a string's size.
std::string trimmed(std::string text) {
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return text;
}

std::vector<cl::Platform> platforms() {
  std::vector<cl::Platform> ids;
  const cl_int code = cl::Platform::get(&ids);
  // The ICD loader reports "no platform" as an error; for us it is an empty list.
  if (code == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */) return {};
  check_cl(code, "clGetPlatformIDs");
  return ids;
}

std::vector<cl::Device> devices(const cl::Platform& platform) {
  std::vector<cl::Device> ids;
  const cl_int code = platform.getDevices(CL_DEVICE_TYPE_ALL, &ids);
  if (code == CL_DEVICE_NOT_FOUND) return {};
  check_cl(code, "clGetDeviceIDs");
  return ids;
}

DeviceInfo describe(int platform_index, const cl::Platform& platform, int device_index, const cl::Device& device) {
  DeviceInfo info;
  info.platform = platform_index;
  info.device = device_index;
  std::string name, extensions;
  check_cl(platform.getInfo(CL_PLATFORM_NAME, &name), "clGetPlatformInfo");
  info.platform_name = trimmed(name);
  check_cl(device.getInfo(CL_DEVICE_NAME, &name), "clGetDeviceInfo");
  info.device_name = trimmed(name);
  cl_device_type type = 0;
  check_cl(device.getInfo(CL_DEVICE_TYPE, &type), "clGetDeviceInfo");
  info.type = (type & CL_DEVICE_TYPE_CPU)           ? "CPU"
              : (type & CL_DEVICE_TYPE_GPU)         ? "GPU"
              : (type & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
              : (type & CL_DEVICE_TYPE_DEFAULT)     ? "default"
                                                    : "custom";
  // fp64: the 1.2 extension string, or a non-empty double capability set (core since 1.2).
  check_cl(device.getInfo(CL_DEVICE_EXTENSIONS, &extensions), "clGetDeviceInfo");
  extensions = " " + trimmed(extensions) + " ";
  cl_device_fp_config fp64_config = 0;
  const cl_int code = device.getInfo(CL_DEVICE_DOUBLE_FP_CONFIG, &fp64_config);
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

// ---- Kernel ----------------------------------------------------------------------------------

void Kernel::set_arg(unsigned index, const DeviceBuffer& buffer) {
  const cl_mem mem = buffer.get();
  set_arg_bytes(index, sizeof(cl_mem), &mem);
}

void Kernel::set_arg_bytes(unsigned index, std::size_t size, const void* value) {
  const cl_int code = kernel_.setArg(index, size, value);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clSetKernelArg(" + name_ + ", argument " + std::to_string(index) +
                              "): " + cl_error_name(code) + " (" + std::to_string(code) + ")");
}

// ---- OpenCLContext --------------------------------------------------------------------------

OpenCLContext::OpenCLContext(const std::string& selector) {
  info_ = select_device(selector, list_devices());
  const cl::Platform platform = platforms().at(static_cast<std::size_t>(info_.platform));
  device_ = devices(platform).at(static_cast<std::size_t>(info_.device));

  const cl_context_properties properties[] = {CL_CONTEXT_PLATFORM, reinterpret_cast<cl_context_properties>(platform()),
                                              0};
  cl_int code = CL_SUCCESS;
  context_ = cl::Context(device_, properties, nullptr, nullptr, &code);
  check_cl(code, "clCreateContext");
  queue_ = cl::CommandQueue(context_, device_, CL_QUEUE_PROFILING_ENABLE, &code);
  check_cl(code, "clCreateCommandQueue");
}

Kernel OpenCLContext::kernel(std::string_view source, const std::string& options, const std::string& name) {
  double build_ms = 0;
  auto key = std::make_pair(options, std::string(source));
  auto found = programs_.find(key);
  if (found == programs_.end()) {
    const auto start = std::chrono::steady_clock::now();
    cl_int code = CL_SUCCESS;
    cl::Program program(context_, key.second, false, &code);
    check_cl(code, "clCreateProgramWithSource");
    code = program.build(device_, options.c_str());
    if (code != CL_SUCCESS) {
      cl_int log_code = CL_SUCCESS;
      std::string log = trimmed(program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_, &log_code));
      while (!log.empty() && log.back() == '\n') log.pop_back();
      throw Error("opencl", std::string("clBuildProgram: ") + cl_error_name(code) + " (" + std::to_string(code) +
                                ") building kernel " + name + " with options \"" + options + "\" on " +
                                info_.device_name + "; build log:\n" + log);
    }
    build_ms = elapsed_ms(start);
    found = programs_.emplace(std::move(key), std::move(program)).first;
  }
  cl_int code = CL_SUCCESS;
  cl::Kernel handle(found->second, name.c_str(), &code);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clCreateKernel(" + name + "): " + cl_error_name(code) + " (" + std::to_string(code) + ")");
  return Kernel(std::move(handle), name, build_ms);
}

DeviceBuffer OpenCLContext::create_buffer(std::size_t bytes, cl_mem_flags flags) {
  cl_int code = CL_SUCCESS;
  cl::Buffer buffer(context_, flags, std::max<std::size_t>(bytes, 1), nullptr, &code);
  check_cl(code, "clCreateBuffer");
  return DeviceBuffer(std::move(buffer), bytes);
}

DeviceBuffer OpenCLContext::create_output_buffer(std::size_t bytes, DeviceTimings* timings) {
  DeviceBuffer buffer = create_buffer(bytes, CL_MEM_WRITE_ONLY);
  if (bytes == 0) return buffer;
  cl::Event event;
  const cl_uchar zero = 0;
  check_cl(queue_.enqueueFillBuffer(buffer.buffer(), zero, 0, bytes, nullptr, &event), "clEnqueueFillBuffer");
  const double ms = wait(event, "clEnqueueFillBuffer");
  if (timings) timings->upload_ms += ms;
  return buffer;
}

DeviceBuffer OpenCLContext::upload(const void* data, std::size_t bytes, DeviceTimings* timings) {
  DeviceBuffer buffer = create_buffer(bytes, CL_MEM_READ_ONLY);
  const double ms = write(buffer, data, bytes);
  if (timings) timings->upload_ms += ms;
  return buffer;
}

double OpenCLContext::write(const DeviceBuffer& buffer, const void* data, std::size_t bytes) {
  if (bytes == 0) return 0;
  cl::Event event;
  check_cl(queue_.enqueueWriteBuffer(buffer.buffer(), CL_FALSE, 0, bytes, data, nullptr, &event),
           "clEnqueueWriteBuffer");
  return wait(event, "clEnqueueWriteBuffer");
}

double OpenCLContext::read(const DeviceBuffer& buffer, void* data, std::size_t bytes) {
  if (bytes == 0) return 0;
  cl::Event event;
  check_cl(queue_.enqueueReadBuffer(buffer.buffer(), CL_FALSE, 0, bytes, data, nullptr, &event), "clEnqueueReadBuffer");
  return wait(event, "clEnqueueReadBuffer");
}

double OpenCLContext::run(const Kernel& kernel, std::size_t global_size, std::size_t local_size) {
  if (global_size == 0) return 0;
  cl::Event event;
  const cl_int code =
      queue_.enqueueNDRangeKernel(kernel.kernel(), cl::NullRange, cl::NDRange(global_size),
                                  local_size ? cl::NDRange(local_size) : cl::NullRange, nullptr, &event);
  if (code != CL_SUCCESS)
    throw Error("opencl", "clEnqueueNDRangeKernel(" + kernel.name() + "): " + cl_error_name(code) + " (" +
                              std::to_string(code) + ")");
  return wait(event, "kernel run");
}

double OpenCLContext::wait(const cl::Event& event, const char* what) {
  check_cl(queue_.flush(), "clFlush");
  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + timeout_;
  auto pause = std::chrono::microseconds(20);
  for (;;) {
    cl_int status = CL_QUEUED;
    check_cl(event.getInfo(CL_EVENT_COMMAND_EXECUTION_STATUS, &status), "clGetEventInfo");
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
  if (event.getProfilingInfo(CL_PROFILING_COMMAND_START, &begin) == CL_SUCCESS &&
      event.getProfilingInfo(CL_PROFILING_COMMAND_END, &end) == CL_SUCCESS && end >= begin)
    return static_cast<double>(end - begin) * 1e-6;
  return elapsed_ms(start);  // no profiling information: the wall time of the wait
}

}  // namespace polyopt
