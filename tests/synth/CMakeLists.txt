# potamoi-synth: generator invariants (in memory) and the written dataset (via data/).
potamoi_cc_test(NAME synth_generator_test SRCS generator_test.cc query_eval_test.cc
  DEPS potamoi::tools_synth LABELS synth TIMEOUT 120)
potamoi_cc_test(NAME synth_dataset_test SRCS dataset_test.cc
  DEPS potamoi::tools_synth LABELS synth TIMEOUT 120)
# The labels of a freshly generated set against its prompts' text, read independently of
# the query field (label_audit.py).
potamoi_py_test(NAME synth_label_audit_test DIR ${CMAKE_CURRENT_SOURCE_DIR} LABELS synth
  TIMEOUT 300)
