# engine_post: REC box decoding + NMS, RES masks, COCO RLE, per-target radar (api engineer).
potamoi_cc_library(NAME engine_post
  SRCS box_decode.cc color_check.cc count_check.cc mask_decode.cc position_check.cc prompt_words.cc radar_check.cc
    radar_cluster.cc
  DEPS potamoi::engine_pre potamoi::data opencv_core opencv_imgproc)
if(POTAMOI_BUILD_BENCHMARKS)
  potamoi_cc_binary(NAME engine_checks_bench SRCS checks_bench.cc
    DEPS potamoi::engine_post benchmark::benchmark opencv_core)
endif()
