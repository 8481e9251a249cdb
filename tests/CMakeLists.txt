# tests/test_<family>[_what].c links evs_<family> (test_app_*: the whole
# runs, evs_app) and evs_media; tests/cli/*.sh run the
# binary end to end. Exit status 77 means "skipped" (with a printed reason).
file(GLOB unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
get_filename_component(EVS_SHARED_DIR ${CMAKE_SOURCE_DIR}/../shared ABSOLUTE)
# Fixture generator for the CLI tests (hostile media from lavfi graphs).
add_executable(mkmedia ${CMAKE_CURRENT_SOURCE_DIR}/tools/mkmedia.c)
target_include_directories(mkmedia PRIVATE ${AVDEVICE_INCLUDE_DIRS})
target_link_libraries(mkmedia PRIVATE PkgConfig::FFMPEG ${AVDEVICE_LINK_LIBRARIES})
# Model files with a value patched and a valid CRC (what only validation refuses).
add_executable(mkmodel ${CMAKE_CURRENT_SOURCE_DIR}/tools/mkmodel.c)
target_link_libraries(mkmodel PRIVATE PkgConfig::FFMPEG m)
set(test_env "EVS_SRC=${CMAKE_SOURCE_DIR}" "EVS_SHARED=${EVS_SHARED_DIR}"
             "EVS=$<TARGET_FILE:evs>" "EVS_BUILD=${CMAKE_BINARY_DIR}"
             "EVS_MKMEDIA=$<TARGET_FILE:mkmedia>" "EVS_MKMODEL=$<TARGET_FILE:mkmodel>")
foreach(f ${unit_tests})
  get_filename_component(n ${f} NAME_WE)
  string(REGEX MATCH "^test_([a-z]+)" _ ${n})
  set(fam ${CMAKE_MATCH_1})
  add_executable(${n} ${f})
  target_include_directories(${n} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # A dropped `return EVS_CHECK_DONE();` would make the test unable to fail.
  target_compile_options(${n} PRIVATE -Werror=unused-result)
  # Tests read their real inputs (clips, images, audio) through media, which
  # not every family links itself.
  target_link_libraries(${n} PRIVATE evs_${fam} evs_media)
  add_test(NAME ${n} COMMAND ${n})
  set_tests_properties(${n} PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "${test_env}"
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TIMEOUT 600)
endforeach()

# Heap checks for code that hands our buffers to uninstrumented libraries
# (swscale, x264): glibc aborts on damaged chunk headers, and freed or new
# memory is filled so stale reads show.
set_property(TEST test_media test_media_capture test_media_scale APPEND PROPERTY ENVIRONMENT
             MALLOC_CHECK_=3 MALLOC_PERTURB_=165)

file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(f ${cli_tests})
  get_filename_component(n ${f} NAME_WE)
  add_test(NAME cli_${n} COMMAND bash ${f})
  set_tests_properties(cli_${n} PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "${test_env}"
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TIMEOUT 600)
endforeach()

# The same heap checks for the end-to-end runs that pass our buffers to
# libswscale, x264 and OpenImageIO (under ASan they are inert).
foreach(t cli_sweep cli_robust cli_record_e2e cli_synth_cli cli_media_cli)
  if(TEST ${t})
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT MALLOC_CHECK_=3 MALLOC_PERTURB_=165)
  endif()
endforeach()

# Fuzz targets: with EVS_FUZZ=ON they are libFuzzer binaries; otherwise a
# plain driver replays the committed seed corpus tests/fuzz/corpus/<name>/.
file(GLOB fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.c)
foreach(f ${fuzz_srcs})
  get_filename_component(n ${f} NAME_WE)
  string(REGEX MATCH "^fuzz_([a-z]+)" _ ${n})
  set(fam ${CMAKE_MATCH_1})
  if(EVS_FUZZ)
    add_executable(${n} ${f})
    target_link_options(${n} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${n} ${f} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/replay.c)
    add_test(NAME ${n} COMMAND ${n} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${n})
  endif()
  target_link_libraries(${n} PRIVATE evs_${fam})
endforeach()

# Run last: no test may turn a device node into a regular file (an output
# renamed onto /dev/null does that when the suite runs as root).
get_property(all_tests DIRECTORY PROPERTY TESTS)
add_test(NAME zz_devnull_intact COMMAND sh -c "test -c /dev/null || { echo '/dev/null is no longer a character device'; exit 1; }")
set_tests_properties(zz_devnull_intact PROPERTIES DEPENDS "${all_tests}")
