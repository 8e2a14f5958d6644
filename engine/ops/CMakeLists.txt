# engine_ops: one op per file pair (docs/engine.md, "Ops"); engine_ops_reference: the
# naive versions the conformance tests compare against.
potamoi_cc_library(NAME engine_ops
  SRCS
    activation.cc
    adaptive_avg_pool.cc
    attention.cc
    channel_stats.cc
    concat.cc
    conv2d.cc
    conv_transpose.cc
    elementwise.cc
    gemm.cc
    gemm_sse.cc
    layer_norm.cc
    linear.cc
    pointwise_mlp.cc
    resize_bilinear.cc
    softmax.cc
  PUBLIC_DEPS potamoi::engine_tensor Eigen3::Eigen absl::strings)
# Run-time ISA dispatch of the GEMM (gemm.cc): on x86-64 the AVX2 and AVX-512 variants are
# compiled with their own flags; each renames Eigen's namespace (gemm_kernel.inc).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(engine_ops PRIVATE gemm_avx2.cc gemm_avx512.cc)
  set_source_files_properties(gemm_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(gemm_avx512.cc PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512vl;-mavx512bw;-mavx2;-mfma;-Wno-maybe-uninitialized")
  # GCC 12 flags the `__Y` placeholder inside its own AVX-512 intrinsics (used by Eigen's
  # kernels) as maybe-uninitialized: a false positive in system headers we cannot change.
  set_source_files_properties(gemm.cc PROPERTIES COMPILE_DEFINITIONS POTAMOI_GEMM_DISPATCH=1)
else()
  set_source_files_properties(gemm.cc PROPERTIES COMPILE_DEFINITIONS POTAMOI_GEMM_DISPATCH=0)
endif()
potamoi_cc_library(NAME engine_ops_reference SRCS reference/reference.cc PUBLIC_DEPS potamoi::engine_ops)

if(POTAMOI_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ops_bench.cc)
  potamoi_cc_binary(NAME engine_ops_bench SRCS ops_bench.cc DEPS potamoi::engine_ops benchmark::benchmark)
endif()
