# The learning core shared by the agent plugins: MLP ensembles, Adam, normaliser, HER replay, the learner.
# Static and position-independent so each plugin links its own copy; the framework never links it.
add_library(aacher_learning STATIC
  src/kernels/kernels.cpp
  src/kernels/kernels_portable.cpp
  src/kernels/kernels_avx2.cpp
  src/kernels/kernels_avx512.cpp
  src/mlp.cpp
  src/adam.cpp
  src/normaliser.cpp
  src/replay.cpp
  src/learner.cpp
  src/learner_update.cpp
  src/learner_checkpoint.cpp)
# One kernel file per instruction set, each built for it whatever the rest is built for; kernels.cpp picks one
# at run time from the CPU's features (src/kernels/kernels.hpp).
set_source_files_properties(src/kernels/kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
set_source_files_properties(src/kernels/kernels_avx512.cpp PROPERTIES
  COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512dq;-mavx512vl;-mavx512bf16;-mavx2;-mfma;-Wno-uninitialized")
# (GCC 12's own AVX-512 headers trip -Wuninitialized: `__m512 __Y = __Y;` in _mm512_undefined_*.)
# Adam's loop uses the vector sqrt only without errno (std::sqrt sets it).
set_source_files_properties(src/adam.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
add_library(aacher::learning ALIAS aacher_learning)
set_target_properties(aacher_learning PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(aacher_learning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aacher_learning PUBLIC aacher_sdk Eigen3::Eigen Threads::Threads)
# Bit-reproducibility: Eigen handles the unaligned head of a buffer with scalar code and the rest with
# packets; without contraction both round a*b+c the same way, so results do not depend on addresses.
# EIGEN_FAST_MATH=0 likewise keeps Eigen's packet sqrt/rsqrt exact (the fast ones differ from the scalar ones).
target_compile_options(aacher_learning PRIVATE -ffp-contract=off)
target_compile_definitions(aacher_learning PRIVATE EIGEN_FAST_MATH=0)
# GCC 12 reports false -Wmaybe-uninitialized inside Eigen 3.4's AVX-512 GEMM kernels (system headers).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(aacher_learning PRIVATE -Wno-maybe-uninitialized)
  if(AACHER_SANITIZE)  # with the sanitizers it reports the same spot (`__m512 __Y = __Y;`) as -Wuninitialized
    target_compile_options(aacher_learning PRIVATE -Wno-uninitialized)
  endif()
endif()
