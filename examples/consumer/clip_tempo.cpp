// clip_tempo CLIP.bvh [MUSIC]: the motion tempo of a clip (and the music's tempo and how the clip's
// beats line up with the music's), through the installed cadence::motion, cadence::audio and
// cadence::eval libraries.
#include <iostream>

#include "audio/analyze.h"
#include "core/error.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"
#include "sync/eval/metrics.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: clip_tempo CLIP.bvh [MUSIC]\n";
    return 2;
  }
  try {
    const cadence::motion::Motion motion = cadence::motion::read_bvh(argv[1]);
    const cadence::motion::MotionBeats beats = cadence::motion::detect_motion_beats(motion);
    std::cout << "motion tempo " << beats.tempo_bpm << " BPM, " << beats.beat_frames.size() << " beats\n";
    if (argc > 2) {
      const cadence::audio::MusicAnalysis music = cadence::audio::analyze_music(argv[2]);
      std::cout << "music tempo " << music.tempo_bpm << " BPM, " << music.beat_times_s.size() << " beats\n";
      const cadence::sync::BeatAlignment a = cadence::sync::measure_beat_alignment(music.beat_times_s, beats.beat_times_s);
      std::cout << "beat alignment score over music beats " << a.score_over_music << "\n";
    }
  } catch (const cadence::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
