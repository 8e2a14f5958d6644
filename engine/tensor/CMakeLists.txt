# engine_tensor: Shape, Tensor views and the per-session bump Arena.
potamoi_cc_library(NAME engine_tensor SRCS arena.cc PUBLIC_DEPS potamoi::engine_base absl::strings)
