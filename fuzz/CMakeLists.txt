# libFuzzer targets (clang only; SAFEFLIGHT_FUZZ=ON, see docs/reliability.md).
# Each is registered twice with CTest: its seed corpus and kept regression
# inputs replayed once, and a short fuzzing run from a fixed seed.
set(SAFEFLIGHT_FUZZ_TARGETS fuzz_script fuzz_interpreter fuzz_scenario fuzz_request fuzz_wav)
set(SAFEFLIGHT_FUZZ_RUNS 20000 CACHE STRING "executions per target in the test's fuzzing run")
# The interpreter runs a few dozen regular expressions per input: about 250
# executions per second under the sanitizers, so its test run is shorter.
set(fuzz_interpreter_RUNS 3000)

# Coverage feedback from the code the targets exercise (only there: coverage
# instrumentation everywhere would slow the sanitizer test run down a lot).
set(fuzzed_sources
  skills/script.cpp skills/skill_library.cpp skills/interpreter.cpp skills/feedback.cpp
  sim/scenario.cpp
  server/agent/requests.cpp server/agent/config.cpp server/agent/audio.cpp)
foreach(src ${fuzzed_sources})
  # The folder whose CMakeLists.txt defines the library (server/ for server/agent/).
  string(REGEX MATCH "^[a-z_]+" dir ${src})
  set_source_files_properties(${PROJECT_SOURCE_DIR}/${src} DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}
                              PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endforeach()

foreach(name ${SAFEFLIGHT_FUZZ_TARGETS})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE safeflight_warnings)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set(extra "")
  if(name STREQUAL "fuzz_scenario")
    set(extra ${PROJECT_SOURCE_DIR}/scenarios)
  endif()
  add_test(NAME ${name}_corpus
           COMMAND ${name} -runs=0 ${corpus} ${regressions} ${extra})
  set(runs ${SAFEFLIGHT_FUZZ_RUNS})
  if(DEFINED ${name}_RUNS AND ${name}_RUNS LESS runs)
    set(runs ${${name}_RUNS})
  endif()
  add_test(NAME ${name}_run
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh --runs ${runs}
                   --seed 1 $<TARGET_FILE:${name}> ${corpus} ${regressions} ${extra})
  set_tests_properties(${name}_corpus ${name}_run PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
target_link_libraries(fuzz_script PRIVATE sf_skills)
target_link_libraries(fuzz_interpreter PRIVATE sf_skills)
target_link_libraries(fuzz_scenario PRIVATE sf_sim)
target_link_libraries(fuzz_request PRIVATE sf_server)
target_link_libraries(fuzz_wav PRIVATE sf_server)
