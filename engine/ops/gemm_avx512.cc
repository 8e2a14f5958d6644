// AVX-512 GEMM variant (compiled with -mavx512f -mavx512dq -mavx512vl -mavx512bw -mfma;
// called only when the CPU has AVX-512F, DQ, VL and BW).
#define Eigen PotamoiEigenAvx512
#define POTAMOI_GEMM_NAME GemmEigenAvx512
#include "engine/ops/gemm_kernel.inc"
