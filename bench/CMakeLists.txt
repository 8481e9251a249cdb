# Benchmarks (not tests): each prints timings for docs/BENCHMARKS.md. The
# scripts here (bench_align, bench_build, ...) drive build/tools/evs.

# The incremental SVD and the eval metrics: docs/benchmarks/linalg.md.
add_executable(bench_linalg bench_linalg.c)
target_link_libraries(bench_linalg PRIVATE evs_linalg evs_eval)

# The corpus GA: docs/benchmarks/corpus.md.
add_executable(bench_corpus bench_corpus.c)
target_link_libraries(bench_corpus PRIVATE evs_corpus)

# Synthesis stages: docs/benchmarks/synth.md.
add_executable(bench_synth bench_synth.c)
target_link_libraries(bench_synth PRIVATE evs_app evs_synth evs_model evs_track evs_vision evs_phon
  evs_media evs_linalg evs_core)

# The face tracker: docs/benchmarks/track.md.
add_executable(bench_track bench_track.c)
target_link_libraries(bench_track PRIVATE evs_track evs_media)

# Decode and encode (run through bench/bench_media): docs/benchmarks/media.md.
add_executable(bench_media bench_media.c)
target_link_libraries(bench_media PRIVATE evs_media evs_core)

# Real samples of a model: size, random-access decode time, coding loss
# (docs/MODEL_FORMAT.md, "Real samples").
add_executable(bench_samples bench_samples.c)
target_link_libraries(bench_samples PRIVATE evs_model evs_media evs_core)

# PSNR and SSIM of one video against another, for speed work that must keep
# the picture (docs/benchmarks/synth.md).
add_executable(bench_compare bench_compare.c)
target_link_libraries(bench_compare PRIVATE evs_eval evs_media evs_core)
