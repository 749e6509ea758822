# Benchmark programs (not tests): each prints medians of repeated runs. See README "Performance".

# Music analysis: the corpus scorer and the speed/memory benchmark.
add_executable(score_beats score_beats.cpp)
target_link_libraries(score_beats PRIVATE cadence::audio CLI11::CLI11 nlohmann_json::nlohmann_json cadence_warnings)
# The bar patterns of the rhythm-pattern phase decision (audio/rhythm_patterns_data.h) from a corpus.
add_executable(learn_rhythm_patterns learn_rhythm_patterns.cpp)
target_link_libraries(learn_rhythm_patterns PRIVATE cadence::audio CLI11::CLI11 nlohmann_json::nlohmann_json cadence_warnings)
add_executable(score_structure score_structure.cpp)
target_link_libraries(score_structure PRIVATE cadence::audio nlohmann_json::nlohmann_json cadence_warnings)
add_executable(bench_audio bench_audio.cpp)
# libsndfile directly too: the 1-hour file is written block by block, never held in memory.
target_link_libraries(bench_audio PRIVATE cadence::audio PkgConfig::SNDFILE cadence_warnings)

# Motion model: BVH read/write and forward kinematics throughput.
add_executable(bench_motion bench_motion.cpp)
target_compile_definitions(bench_motion PRIVATE CADENCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_motion PRIVATE cadence::motion cadence_warnings)

# Motion beats: annotate throughput, parse / FK / ST-PCA breakdown, one core and all cores.
add_executable(bench_annotate bench_annotate.cpp)
target_compile_definitions(bench_annotate PRIVATE CADENCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_annotate PRIVATE cadence::motion cadence_warnings)

# Alignment report: metrics and page rendering on a 5-minute 120 fps dance; the page's load
# time in Chromium is measured by bench/report_load.sh.
add_executable(bench_report bench_report.cpp)
target_link_libraries(bench_report PRIVATE cadence::sync cadence_warnings)

# Dance synthesis end to end: a 3-minute song against a 40-clip database, and growth.
add_executable(bench_dance bench_dance.cpp)
target_compile_definitions(bench_dance PRIVATE CADENCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_dance PRIVATE cadence::sync cadence::audio cadence::motion cadence_warnings)

# The annotate benchmark database: ~2000 small clips made from the shared 22-joint clips,
# written outside the repository (research-only data, never committed).
add_executable(make_bench_db make_bench_db.cpp)
target_compile_definitions(make_bench_db PRIVATE CADENCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(make_bench_db PRIVATE cadence::motion cadence_warnings)
