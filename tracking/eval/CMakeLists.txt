# tracking/eval: the study's metrics, the alignment of a reference in another frame and clock, and
# the TMS target error.
nasion_add_library(tracking_eval SOURCES src/Eval.cpp src/TargetError.cpp
  PUBLIC_DEPS nasion::tracking_core)
nasion_add_unit_test(eval SOURCES test/EvalTest.cpp test/TargetErrorTest.cpp
  LIBS nasion::tracking_eval)
