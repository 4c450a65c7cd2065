cmake_minimum_required(VERSION 3.18)
project(polyopt VERSION 0.1.0 LANGUAGES C CXX)

option(POLYOPT_BUILD_TESTS "Build the Catch2 test binary" ${PROJECT_IS_TOP_LEVEL})
option(POLYOPT_BUILD_CLI "Build the polyopt executable" ${PROJECT_IS_TOP_LEVEL})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCL REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG REQUIRED)

# Warnings for everything we compile, as an INTERFACE target.
add_library(polyopt_warnings INTERFACE)
target_compile_options(polyopt_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion>)

# Data files (the glass catalogue, the OpenCL kernels) are compiled into the library so the
# binary needs no files beside it. polyopt_embed(<out var> <file> <function name>) generates a
# source defining `std::string_view <function name>()`.
function(polyopt_embed out_var file function_name)
  set(input "${CMAKE_CURRENT_SOURCE_DIR}/${file}")
  set(output "${CMAKE_CURRENT_BINARY_DIR}/embedded/${function_name}.cpp")
  add_custom_command(
    OUTPUT "${output}"
    COMMAND ${CMAKE_COMMAND} -DINPUT=${input} -DOUTPUT=${output} -DFUNCTION=${function_name}
            -P "${CMAKE_CURRENT_SOURCE_DIR}/scripts/embed.cmake"
    DEPENDS "${input}" "${CMAKE_CURRENT_SOURCE_DIR}/scripts/embed.cmake"
    COMMENT "Embedding ${file}")
  set(${out_var} "${output}" PARENT_SCOPE)
endfunction()

polyopt_embed(glass_catalog_cpp src/optics/glass_catalog.json embedded_glass_catalog)
polyopt_embed(exact_tracer_cl_cpp kernels/exact_tracer.cl embedded_exact_tracer_kernel)
polyopt_embed(blob_header_cpp kernels/polyopt_blob.h embedded_blob_header)
polyopt_embed(render_cl_cpp kernels/render.cl embedded_render_kernel)

add_library(polyopt STATIC
  src/base/atomic_file.cpp
  src/base/suggest.cpp
  src/base/text_encoding.cpp
  src/base/json_fields.cpp
  src/poly/monomial_index.cpp
  src/optics/material.cpp
  src/optics/agf_catalog.cpp
  src/optics/tracer.cpp
  src/optics/elements.cpp
  src/optics/paraxial.cpp
  src/optics/ghost.cpp
  src/compile/prescription.cpp
  src/compile/import/lens_import.cpp
  src/compile/import/lens_draft.cpp
  src/compile/import/zemax.cpp
  src/compile/import/codev.cpp
  src/compile/import/pbrt.cpp
  src/compile/compiler.cpp
  src/compile/ray_aiming.cpp
  src/compile/ray_set.cpp
  src/compile/fit.cpp
  src/compile/ray_csv.cpp
  src/compile/eval_plan.cpp
  src/compile/evaluator.cpp
  src/compile/aperture_pruning.cpp
  src/compile/symmetric_form.cpp
  src/compile/sampling.cpp
  src/emit/blob.cpp
  src/emit/spelling.cpp
  src/emit/emitter.cpp
  src/emit/sampling_emitter.cpp
  src/device/opencl_host.cpp
  src/device/exact_device.cpp
  src/device/validate.cpp
  src/device/c_target.cpp
  src/device/calibration.cpp
  src/render/image.cpp
  src/render/scene.cpp
  src/render/scene_file.cpp
  src/render/renderer.cpp
  src/render/flare.cpp
  src/render/device_renderer.cpp
  src/plot/svg.cpp
  src/plot/axes.cpp
  src/plot/field_rays.cpp
  src/plot/plots.cpp
  src/plot/layout_plot.cpp
  src/plot/spots_plot.cpp
  src/plot/fans_plot.cpp
  src/plot/distortion_plot.cpp
  src/plot/vignetting_plot.cpp
  src/plot/error_plot.cpp
  src/plot/report.cpp
  ${glass_catalog_cpp}
  ${exact_tracer_cl_cpp}
  ${blob_header_cpp}
  ${render_cl_cpp}
)
add_library(polyopt::polyopt ALIAS polyopt)
target_include_directories(polyopt PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/src" "${CMAKE_CURRENT_SOURCE_DIR}/kernels")
target_compile_features(polyopt PUBLIC cxx_std_17)
target_compile_definitions(polyopt PUBLIC CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(polyopt PUBLIC fmt::fmt nlohmann_json::nlohmann_json OpenCL::OpenCL ${CMAKE_DL_LIBS}
                      PRIVATE polyopt_warnings Eigen3::Eigen PNG::PNG)

if(POLYOPT_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  add_executable(polyopt_cli
    src/cli/main.cpp
    src/cli/commands.cpp
    src/cli/common.cpp
    src/cli/compile_command.cpp
    src/cli/focus_command.cpp
    src/cli/eval_command.cpp
    src/cli/print_command.cpp
    src/cli/glass_command.cpp
    src/cli/validate_command.cpp
    src/cli/bench_command.cpp
    src/cli/devices_command.cpp
    src/cli/sample_command.cpp
    src/cli/render_command.cpp
    src/cli/plot_command.cpp
    src/cli/report_command.cpp
    src/cli/import_command.cpp)
  set_target_properties(polyopt_cli PROPERTIES OUTPUT_NAME polyopt)
  target_link_libraries(polyopt_cli PRIVATE polyopt::polyopt CLI11::CLI11 polyopt_warnings)

endif()

if(POLYOPT_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2 REQUIRED)
  add_executable(polyopt_tests
    tests/main.cpp
    tests/base/suggest_test.cpp
    tests/base/text_encoding_test.cpp
    tests/base/json_fields_test.cpp
    tests/base/parallel_test.cpp
    tests/poly/trunc_poly_test.cpp
    tests/poly/poly_term_test.cpp
    tests/poly/monomial_index_test.cpp
    tests/poly/composition_test.cpp
    tests/poly/format_test.cpp
    tests/poly/series_test.cpp
    tests/optics/material_test.cpp
    tests/optics/agf_catalog_test.cpp
    tests/optics/ray_transfer_test.cpp
    tests/optics/tracer_test.cpp
    tests/optics/coating_test.cpp
    tests/optics/ghost_test.cpp
    tests/optics/elements_test.cpp
    tests/optics/paraxial_test.cpp
    tests/optics/supplement_example_test.cpp
    tests/compile/prescription_test.cpp
    tests/compile/import/lens_import_test.cpp
    tests/compile/import/zemax_test.cpp
    tests/compile/import/codev_test.cpp
    tests/compile/import/pbrt_test.cpp
    tests/compile/aperture_pruning_test.cpp
    tests/compile/compiler_test.cpp
    tests/compile/eval_plan_test.cpp
    tests/compile/evaluator_test.cpp
    tests/compile/fit_test.cpp
    tests/compile/ray_aiming_test.cpp
    tests/compile/ray_csv_test.cpp
    tests/compile/ray_set_test.cpp
    tests/compile/symmetric_form_test.cpp
    tests/compile/sampling_test.cpp
    tests/emit/blob_test.cpp
    tests/emit/opencl_emitter_test.cpp
    tests/emit/emitter_test.cpp
    tests/emit/sampling_emitter_test.cpp
    tests/device/c_target_test.cpp
    tests/device/calibration_test.cpp
    tests/device/exact_device_test.cpp
    tests/device/validate_test.cpp
    tests/render/image_test.cpp
    tests/render/renderer_test.cpp
    tests/render/flare_test.cpp
    tests/render/device_renderer_test.cpp
    tests/render/scene_test.cpp
    tests/render/scene_file_test.cpp
    tests/lenses/corpus_test.cpp
    tests/cli/cli_test.cpp
    tests/plot/plot_test.cpp
    tests/fuzz/regression_test.cpp
  )
  # The plot tests read the PNGs that rsvg-convert and Chromium render.
  find_package(PNG REQUIRED)
  target_link_libraries(polyopt_tests PRIVATE polyopt::polyopt Catch2::Catch2 PNG::PNG polyopt_warnings)
  target_compile_definitions(polyopt_tests PRIVATE
    POLYOPT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  if(POLYOPT_BUILD_CLI)
    # The end-to-end tests run the real binary.
    add_dependencies(polyopt_tests polyopt_cli)
    target_compile_definitions(polyopt_tests PRIVATE POLYOPT_BINARY="$<TARGET_FILE:polyopt_cli>")
  endif()
  # The renderer's C header must stay strict C99.
  add_library(polyopt_blob_c99 OBJECT tests/emit/blob_header_c99.c)
  set_target_properties(polyopt_blob_c99 PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_include_directories(polyopt_blob_c99 PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/kernels")
  target_compile_options(polyopt_blob_c99 PRIVATE -Wall -Wextra -pedantic -Werror)
  add_dependencies(polyopt_tests polyopt_blob_c99)
  # One CTest entry per tag group, so slow or device tests can be filtered with ctest -R / -E.
  add_test(NAME unit COMMAND polyopt_tests "~[cli]~[pocl]~[corpus]")
  add_test(NAME pocl COMMAND polyopt_tests "[pocl]~[corpus]~[cli]")
  add_test(NAME cli COMMAND polyopt_tests "[cli]")
  add_test(NAME tracer_kernel_build COMMAND polyopt_cli devices)
  add_test(NAME corpus COMMAND polyopt_tests "[corpus]~[fit]")
  # The fitted corpus: a fit of every lens at its configured degree (about a minute in Release).
  add_test(NAME corpus_fit COMMAND polyopt_tests "[corpus][fit]")
endif()

# --- The CUDA target on a GPU (tests/cuda), built only where the CUDA toolkit is found -------
# polyopt_cuda_check runs the generated CUDA kernel of the double Gauss against the exact tracer
# and prints the figures validate prints; CTest counts it as skipped (exit 77) without a GPU.
if(POLYOPT_BUILD_TESTS AND POLYOPT_BUILD_CLI)
  include(CheckLanguage)
  if(NOT DEFINED CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)  # where NVIDIA's installer puts it, off PATH
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(cuda_check_dir "${CMAKE_CURRENT_BINARY_DIR}/cuda_check")
    set(cuda_check_degree 9)
    add_custom_command(
      OUTPUT "${cuda_check_dir}/double_gauss_50mm.cuh"
      COMMAND ${CMAKE_COMMAND} -E make_directory "${cuda_check_dir}"
      COMMAND polyopt_cli compile "${CMAKE_CURRENT_SOURCE_DIR}/lenses/double_gauss_50mm.json"
              --degree ${cuda_check_degree} --target cuda -o "${cuda_check_dir}"
      DEPENDS polyopt_cli "${CMAKE_CURRENT_SOURCE_DIR}/lenses/double_gauss_50mm.json"
      COMMENT "Generating the CUDA target of the double Gauss")
    add_executable(polyopt_cuda_check tests/cuda/cuda_check.cpp tests/cuda/cuda_trace.cu
                   "${cuda_check_dir}/double_gauss_50mm.cuh")
    target_include_directories(polyopt_cuda_check PRIVATE "${cuda_check_dir}")
    target_compile_definitions(polyopt_cuda_check PRIVATE
      POLYOPT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" POLYOPT_CUDA_DEGREE=${cuda_check_degree}
      POLYOPT_CUDA_HEADER="double_gauss_50mm.cuh" POLYOPT_CUDA_KERNEL=double_gauss_50_mm_f_2_trace_rays)
    target_compile_options(polyopt_cuda_check PRIVATE "$<$<COMPILE_LANGUAGE:CUDA>:SHELL:-Werror all-warnings>")
    target_link_libraries(polyopt_cuda_check PRIVATE polyopt::polyopt CUDA::cudart)
    add_test(NAME cuda_check COMMAND polyopt_cuda_check)
    set_tests_properties(cuda_check PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()

# --- Robustness: fuzz targets (POLYOPT_FUZZ) -------------------------------------------------
# libFuzzer executables in tests/fuzz/, built by scripts/fuzz.sh in its own build directory
# (build-fuzz). The library they link is instrumented for coverage and built with ASan and UBSan,
# so a bug anywhere under src/ that an input reaches is reported.
option(POLYOPT_FUZZ "Build the libFuzzer targets (tests/fuzz; needs clang)" OFF)
if(POLYOPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "POLYOPT_FUZZ needs clang (libFuzzer); configure with CXX=clang++, got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(polyopt_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_compile_options(polyopt PRIVATE -fsanitize=fuzzer-no-link ${polyopt_sanitizers})
  foreach(target fuzz_prescription fuzz_rays_csv fuzz_blob fuzz_compile fuzz_import)
    add_executable(${target} tests/fuzz/${target}.cpp)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer ${polyopt_sanitizers})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer ${polyopt_sanitizers})
    target_link_libraries(${target} PRIVATE polyopt::polyopt polyopt_warnings)
  endforeach()
endif()
# --- end of the robustness block ------------------------------------------------------------
