# potamoi-synth: seeded, deterministic WaterVG-format synthetic data (docs/dataset.md,
# "Synthetic generator"). tools_synth is the library the load-test client links.
potamoi_cc_library(NAME tools_synth
  SRCS
    camera_model.cc
    dataset_gen.cc
    generator.cc
    object_model.cc
    prompt_grammar.cc
    query_eval.cc
    radar_sim.cc
    scene_layout.cc
    scene_render.cc
    stats.cc
  PUBLIC_DEPS
    potamoi::data
    absl::status
    absl::statusor
    absl::strings
    absl::str_format
    nlohmann_json::nlohmann_json
    opencv_core
    opencv_imgproc
    opencv_imgcodecs
    Threads::Threads)

potamoi_cc_binary(NAME potamoi-synth
  SRCS main.cc
  DEPS potamoi::tools_synth CLI11::CLI11)

if(POTAMOI_BUILD_BENCHMARKS)
  potamoi_cc_binary(NAME synth_bench
    SRCS synth_bench.cc
    DEPS potamoi::tools_synth benchmark::benchmark)
endif()
