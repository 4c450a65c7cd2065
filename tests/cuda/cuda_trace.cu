// The CUDA target on a GPU: the generated header's batch kernel over a buffer of rays, for
// cuda_check.cpp. POLYOPT_CUDA_HEADER and POLYOPT_CUDA_KERNEL are set by CMake.
#include <cuda_runtime.h>

#include <cstdio>

#include POLYOPT_CUDA_HEADER

extern "C" int polyopt_cuda_trace_rays(const float* rays_in, float* rays_out, int n_rays, int repeat, float* kernel_ms,
                                       char* message, int message_size) {
  int devices = 0;
  cudaError_t status = cudaGetDeviceCount(&devices);
  if (status != cudaSuccess || devices == 0) {
    std::snprintf(message, message_size, "no CUDA device (%s)",
                  status != cudaSuccess ? cudaGetErrorString(status) : "none found");
    return 1;
  }
  cudaDeviceProp prop;
  cudaGetDeviceProperties(&prop, 0);
  float *in = nullptr, *out = nullptr;
  const size_t in_bytes = sizeof(float) * 5 * (size_t)n_rays, out_bytes = sizeof(float) * 6 * (size_t)n_rays;
  cudaEvent_t start, stop;
  if (cudaMalloc(&in, in_bytes) != cudaSuccess || cudaMalloc(&out, out_bytes) != cudaSuccess ||
      cudaMemcpy(in, rays_in, in_bytes, cudaMemcpyHostToDevice) != cudaSuccess) {
    std::snprintf(message, message_size, "cannot allocate or upload on %s", prop.name);
    return 2;
  }
  cudaEventCreate(&start);
  cudaEventCreate(&stop);
  const int threads = 256, blocks = (n_rays + threads - 1) / threads;
  POLYOPT_CUDA_KERNEL<<<blocks, threads>>>(in, out, n_rays);  // warm-up
  float best = 0;
  for (int r = 0; r < repeat; ++r) {
    cudaEventRecord(start);
    POLYOPT_CUDA_KERNEL<<<blocks, threads>>>(in, out, n_rays);
    cudaEventRecord(stop);
    cudaEventSynchronize(stop);
    float ms = 0;
    cudaEventElapsedTime(&ms, start, stop);
    if (r == 0 || ms < best) best = ms;
  }
  status = cudaMemcpy(rays_out, out, out_bytes, cudaMemcpyDeviceToHost);
  cudaFree(in);
  cudaFree(out);
  if (status != cudaSuccess) {
    std::snprintf(message, message_size, "kernel failed on %s: %s", prop.name, cudaGetErrorString(status));
    return 2;
  }
  *kernel_ms = best;
  std::snprintf(message, message_size, "%s", prop.name);
  return 0;
}
