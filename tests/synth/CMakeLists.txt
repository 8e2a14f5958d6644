# potamoi-synth: generator invariants (in memory) and the written dataset (via data/).
potamoi_cc_test(NAME synth_generator_test SRCS generator_test.cc query_eval_test.cc
  DEPS potamoi::tools_synth LABELS synth TIMEOUT 120)
potamoi_cc_test(NAME synth_dataset_test SRCS dataset_test.cc
  DEPS potamoi::tools_synth LABELS synth TIMEOUT 120)
