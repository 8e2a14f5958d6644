// AVX2 + FMA GEMM variant (compiled with -mavx2 -mfma; called only when the CPU has them).
#define Eigen PotamoiEigenAvx2
#define POTAMOI_GEMM_NAME GemmEigenAvx2
#include "engine/ops/gemm_kernel.inc"
