# potamoi-engine-info: model description (config, params, MACs per module) and timing.
potamoi_cc_binary(NAME potamoi-engine-info SRCS engine_info.cc DEPS potamoi::engine_model)
