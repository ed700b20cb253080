# The benchmark library on tiny inputs: the timing helpers, parameter counts against the PyTorch
# reference (scripts/bench_reference.py params), and each measurement's results.
wmfc_test(test_bench
  SOURCES bench_test.cpp
  DEPS wmfc_bench)
