# Benchmark programs (not tests): each prints medians of repeated runs. See README "Performance".

# Music analysis: the corpus scorer and the speed/memory benchmark (issue 4).
add_executable(score_beats score_beats.cpp)
target_link_libraries(score_beats PRIVATE cadence::audio cadence_warnings)
