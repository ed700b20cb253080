# Helpers that give every wmfc target the same flags and the shared LibTorch precompiled header.
#
# Every translation unit that includes <torch/torch.h> costs ~20 s to compile; with one
# precompiled header reused by all targets it costs that once per build.

add_library(wmfc_torch INTERFACE)
set_target_properties(wmfc_torch PROPERTIES EXPORT_NAME torch_deps)
target_include_directories(wmfc_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_libraries(wmfc_torch INTERFACE ${TORCH_LIBRARIES})
if(WMFC_SANITIZE_LINK_OPTION)
  target_link_options(wmfc_torch INTERFACE ${WMFC_SANITIZE_LINK_OPTION})
endif()

add_library(wmfc_pch STATIC ${CMAKE_CURRENT_LIST_DIR}/pch.cpp)
target_link_libraries(wmfc_pch PUBLIC wmfc_torch)
target_precompile_headers(wmfc_pch PRIVATE <torch/torch.h>)

# Headers are included by their path from the repository root ("core/config.h"); installed, the
# same paths lie under include/wmfc/. The installed target is wmfc::<folder> (cmake/install.cmake).
function(wmfc_public_headers name)
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                            $<INSTALL_INTERFACE:include/wmfc>)
  string(REGEX REPLACE "^wmfc_" "" short ${name})
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${short})
endfunction()

# wmfc_library(NAME SOURCES a.cpp b.cpp PUBLIC_DEPS ... PRIVATE_DEPS ...)
function(wmfc_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  wmfc_public_headers(${name})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_precompile_headers(${name} REUSE_FROM wmfc_pch)
endfunction()

# wmfc_test(NAME SOURCES ... DEPS ... [LABEL unit|integration] [TIMEOUT s] [USES_BINARY])
# One GoogleTest executable; each test case becomes a ctest test carrying the label.
# USES_BINARY: the tests run build/wmfc (WMFC_BINARY), so it is built first.
function(wmfc_test name)
  cmake_parse_arguments(ARG "USES_BINARY" "LABEL;TIMEOUT" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    WMFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    WMFC_BINARY="$<TARGET_FILE:wmfc>")
  target_precompile_headers(${name} REUSE_FROM wmfc_pch)
  if(ARG_USES_BINARY)
    add_dependencies(${name} wmfc)
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()

# wmfc_python_tests(PREFIX MODULE CASES case ... [TIMEOUT s] [ENVIRONMENT VAR=value ...])
# Python unittest cases run by Debian's /usr/bin/python3 from the calling folder, label unit: one
# ctest test PREFIX.<case> per case, running `python3 -m unittest -v MODULE.<case>` (MODULE a
# module or module.Class; "" when each case names its own module).
function(wmfc_python_tests prefix module)
  cmake_parse_arguments(ARG "" "TIMEOUT" "CASES;ENVIRONMENT" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  set(environment ${ARG_ENVIRONMENT} PYTHONDONTWRITEBYTECODE=1)
  foreach(case ${ARG_CASES})
    set(unittest ${case})
    if(module)
      set(unittest ${module}.${case})
    endif()
    add_test(NAME ${prefix}.${case} COMMAND /usr/bin/python3 -m unittest -v ${unittest}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${prefix}.${case} PROPERTIES LABELS unit TIMEOUT ${ARG_TIMEOUT}
      ENVIRONMENT "${environment}")
  endforeach()
endfunction()
