#!/bin/sh
# Guards the GEMM ISA dispatch (engine/ops/gemm_kernel.inc): objects compiled with
# -mavx2/-mavx512* must not emit weak (COMDAT) symbols outside their renamed Eigen
# namespace, or the linker could hand AVX code to callers on CPUs without it.
# Usage: check_isa_symbols.sh OBJECT...   (skips when nm is unavailable)
command -v nm >/dev/null 2>&1 || { echo "nm not found; skipping"; exit 0; }
status=0
for obj in "$@"; do
  case "$obj" in *gemm_avx*) ;; *) continue ;; esac
  bad=$(nm -C "$obj" | grep -E ' [WVu] ' | grep -v -E 'PotamoiEigen(Avx2|Avx512)|DW\.ref\.__gxx_personality_v0')
  if [ -n "$bad" ]; then
    echo "$obj exports shared weak symbols:"; echo "$bad"; status=1
  fi
done
exit $status
