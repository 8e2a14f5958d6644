// Baseline GEMM variant: the build's default flags (x86-64 SSE2 unless POTAMOI_NATIVE).
#define Eigen PotamoiEigenBase
#define POTAMOI_GEMM_NAME GemmEigenBase
#include "engine/ops/gemm_kernel.inc"
