# Fuzz targets, one per parser of outside bytes (docs/reliability.md), built two ways:
# - WMFC_FUZZ=ON (clang, scripts/fuzz.sh, build-fuzz/): libFuzzer executables fuzz/<target>,
#   every wmfc library compiled with coverage feedback and ASan + UBSan (top-level CMakeLists);
#   ctest -L integration there runs each for 10,000 inputs.
# - the normal build with tests: one driver, wmfc_fuzz_replay, that replays the seed corpora
#   (fuzz/corpus/<target>) and the inputs of fixed findings (fuzz/regressions/<target>) through
#   every target, as unit tests, so that CI keeps the findings fixed without clang.
set(WMFC_FUZZ_TARGETS
    fuzz_config fuzz_manifest fuzz_bands fuzz_latent_file fuzz_truth_csv fuzz_photo_csv
    fuzz_raw_frames fuzz_http fuzz_checkpoint fuzz_mcap)
# Everything a target links (the HTTP target reuses the serve tests' tiny detector, which needs
# GoogleTest's headers and library).
find_package(GTest REQUIRED)
set(WMFC_FUZZ_DEPS wmfc_cli GTest::gtest)

if(WMFC_FUZZ)
  foreach(name ${WMFC_FUZZ_TARGETS})
    add_executable(${name} ${name}.cpp)
    target_compile_definitions(${name} PRIVATE WMFC_LIBFUZZER)
    target_link_libraries(${name} PRIVATE ${WMFC_FUZZ_DEPS})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_precompile_headers(${name} REUSE_FROM wmfc_pch)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
    set(dict "")
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dict/${name}.dict)
      set(dict -dict=${CMAKE_CURRENT_SOURCE_DIR}/dict/${name}.dict)
    endif()
    # A short run from the seeds: 10,000 inputs. libFuzzer writes the inputs it adds into the
    # first corpus folder, so that is an emptied one in the build tree, never the seeds.
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_10k/${name})
    add_test(NAME ${name}_10k
             COMMAND sh -c "rm -rf '${work}' && mkdir -p '${work}' && exec \"$0\" \"$@\""
                     $<TARGET_FILE:${name}> -runs=10000 -seed=1 -timeout=30 -rss_limit_mb=4096
                     ${dict} ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(${name}_10k PROPERTIES LABELS integration TIMEOUT 900)
  endforeach()
  add_custom_target(fuzz DEPENDS ${WMFC_FUZZ_TARGETS})
elseif(WMFC_BUILD_TESTS)
  list(TRANSFORM WMFC_FUZZ_TARGETS APPEND .cpp OUTPUT_VARIABLE sources)
  add_executable(wmfc_fuzz_replay replay_main.cpp ${sources})
  target_link_libraries(wmfc_fuzz_replay PRIVATE ${WMFC_FUZZ_DEPS})
  target_include_directories(wmfc_fuzz_replay PRIVATE ${PROJECT_SOURCE_DIR})
  target_precompile_headers(wmfc_fuzz_replay REUSE_FROM wmfc_pch)
  foreach(name ${WMFC_FUZZ_TARGETS})
    add_test(NAME ${name}_replay
             COMMAND wmfc_fuzz_replay ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(${name}_replay PROPERTIES LABELS unit TIMEOUT 120)
  endforeach()
endif()
