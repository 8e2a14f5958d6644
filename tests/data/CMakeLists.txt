# Tests for potamoi::data (label "data": ctest -L data).
foreach(name rle enums calibration radar_csv annotation_json dataset_io image_header file_io)
  potamoi_cc_test(NAME data_${name}_test SRCS ${name}_test.cc DEPS potamoi::data LABELS data)
endforeach()
