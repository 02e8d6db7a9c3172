stepover_add_library(stepover_eval
  SOURCES disparity_metrics.cc sha256.cc sweep.cc dataset.cc metrics.cc evaluate.cc eval_journal.cc report.cc plots.cc check.cc real_stereo.cc real_data.cc
    eval_benchmark.cc
  DEPS stepover_robust stepover_paper stepover_stereo stepover_pipeline stepover_render stepover_core)
# opencv-sgbm-wls and opencv-qds (ximgproc, stereo) are in the module stepover-opencv.so
# (eval/opencv_peers.h, app/CMakeLists.txt).
# SceneLock::Impl holds a type of dataset.cc's anonymous namespace: fine in its own
# translation unit, a -Wsubobject-linkage warning inside a unity batch.
set_source_files_properties(dataset.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# Real data (issue 6).
stepover_add_test(eval/disparity_metrics SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/disparity_metrics_test.cc
  DEPS stepover_eval TIMEOUT 120)
stepover_add_test(eval/real_matchers SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/real_matchers_test.cc
  DEPS stepover_eval TIMEOUT 120)

# Evaluation suite (issue 5).
stepover_add_test(eval/sweep SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/sweep_test.cc DEPS stepover_eval TIMEOUT 600)
stepover_add_test(eval/dataset SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/dataset_test.cc DEPS stepover_eval TIMEOUT 120)
stepover_add_test(eval/check SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/check_test.cc DEPS stepover_eval TIMEOUT 60)
stepover_add_test(eval/ci_check SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/ci_check_test.cc DEPS stepover_core TIMEOUT 120
  FILTER CiCheck.*)
# The accuracy gate on 24 draws from the broad sweep (about 45 s on 2 cores here), label
# `accuracy`: the sanitizer pass leaves it out (it checks numbers, not memory; the same
# code runs in the other tests there).
if(STEPOVER_TESTS)
stepover_test_executable(eval/ci_check ci_check_exe)
add_test(NAME eval/ci_broad_check COMMAND ${ci_check_exe} --gtest_filter=CiBroad.*)
set_tests_properties(eval/ci_broad_check PROPERTIES TIMEOUT 600 LABELS accuracy
  ENVIRONMENT "STEPOVER_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
endif()
# Every output file read the way its users read it, with OpenCV (issue 11).
stepover_add_test(eval/user_formats SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/user_formats_test.cc
  DEPS stepover_eval TIMEOUT 120)
stepover_add_test(eval/metrics SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/metrics_test.cc DEPS stepover_eval TIMEOUT 60)
# Regressions of the readers' fuzzing (issue 14, fuzz/).
stepover_add_test(eval/readers SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/readers_test.cc DEPS stepover_eval TIMEOUT 60)
# Injected faults (issue 14): full disk, read-only folder, vanishing files, two processes
# on one dataset folder; mounts tmpfs (root). One binary, a CTest test per fault (GTest
# filter), so that each stays seconds long and they run in parallel.
stepover_add_test(eval/faults_disk_full SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/faults_test.cc DEPS stepover_eval
  TIMEOUT 240 FILTER DiskFull.*)
if(STEPOVER_TESTS)
stepover_test_executable(eval/faults_disk_full faults_exe)
foreach(fault disk_full_eval:DiskFullEval read_only:ReadOnly vanish:Vanish two_processes:TwoProcesses)
  string(REPLACE ":" ";" fault "${fault}")
  list(GET fault 0 name)
  list(GET fault 1 suite)
  add_test(NAME eval/faults_${name} COMMAND ${faults_exe} --gtest_filter=${suite}.*)
  set_tests_properties(eval/faults_${name} PROPERTIES TIMEOUT 240 ENVIRONMENT "STEPOVER_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
endforeach()
endif()

# Datasets on a real Slurm cluster (issue 13), label `slurm` (`scripts/test.sh slurm`;
# needs root, slurm-wlm and munge): a one-node cluster (scripts/slurm-local.sh) is a CTest
# fixture, started before the array-job test and stopped after it, even when it fails.
# The cluster's folder holds Unix sockets (paths under 108 bytes), so it lives in the
# temporary folder, named for this build folder, rather than under a long build path.
if(STEPOVER_TESTS)
string(SHA1 _build_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${_build_hash}" 0 10 _build_hash)
set(_tmp "$ENV{TMPDIR}")
if(NOT _tmp)
  set(_tmp "/tmp")
endif()
set(STEPOVER_SLURM_TEST_DIR "${_tmp}/stepover-slurm-${_build_hash}" CACHE PATH
    "Folder of the slurm tests' one-node cluster (short: it holds Unix sockets)")
add_test(NAME eval/slurm_cluster_start COMMAND ${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh start)
add_test(NAME eval/slurm_cluster_stop COMMAND ${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh stop)
stepover_add_test(eval/slurm_dataset SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/slurm_dataset_test.cc
  DEPS stepover_eval TIMEOUT 120)
set_tests_properties(eval/slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster TIMEOUT 60)
set_tests_properties(eval/slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster TIMEOUT 60)
set_tests_properties(eval/slurm_dataset PROPERTIES FIXTURES_REQUIRED slurm_cluster)
foreach(t eval/slurm_cluster_start eval/slurm_dataset eval/slurm_cluster_stop)
  set_property(TEST ${t} APPEND PROPERTY LABELS slurm)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "STEPOVER_SLURM_DIR=${STEPOVER_SLURM_TEST_DIR}"
                                                     "SLURM_CONF=${STEPOVER_SLURM_TEST_DIR}/etc/slurm.conf")
endforeach()
endif()
# Resumable eval (issue 14): SIGKILLs at random points, then the same results.
stepover_add_test(eval/resume SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/resume_test.cc DEPS stepover_eval TIMEOUT 600)
# Memory flat over a long sweep (issue 14): peak RSS at 200 and 2000 tiny pairs.
stepover_add_test(eval/memory SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/memory_test.cc DEPS stepover_core TIMEOUT 300)
