// clip_tempo CLIP.bvh [MUSIC]: the motion tempo of a clip (and the music's tempo), through the installed
// cadence::motion and cadence::audio libraries.
#include <iostream>

#include "audio/analyze.h"
#include "core/error.h"
#include "motion/bvh.h"
#include "motion/motion_beats.h"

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
    }
  } catch (const cadence::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
