// Onset strength envelope: SuperFlux (Böck & Widmer, "Maximum filter vibrato suppression for onset
// detection", DAFx 2013).
//
// Pipeline (all parameters in OnsetOptions):
//   1. mono signal; above 32 kHz it is decimated by an integer factor D (windowed-sinc low-pass) to
//      sample_rate / D in [16, 32) kHz: onsets need no content above ~16 kHz, and this halves the FFT cost;
//   2. STFT (stft.h), Hann window of ~window_s (rounded to a power of two), hop = round(rate / frames_per_s),
//      so the actual frame rate is rate / hop (e.g. 22050 / 220 = 100.23 frames/s), kept exactly;
//   3. triangular filterbank with bands_per_octave bands per octave between min_hz and max_hz, centred on
//      FFT bins (bands that would share a bin are merged, as in madmom);
//   4. log compression log10(1 + log_gain * m): log_gain = 1e5 puts the knee at -100 dBFS, the 16-bit noise
//      floor, so the flux measures level ratios (a -20 dB copy gives the same beats) and peaks early in
//      slow attacks;
//   5. SuperFlux: sum over bands of max(0, L[t][b] - max(L[t - diff_frames][b-1..b+1])) (a 3-band maximum
//      filter over the reference frame suppresses vibrato);
//   6. normalization: divided by the standard deviation over the file (values >= 0, dimensionless).
// The same flux over the bands below low_band_max_hz is returned as low_values (bass/kick onsets), used to
// find downbeats; the flux of the bands between low_band_max_hz and 2 kHz and above 2 kHz as mid_values and
// high_values (with low_values, the three bands of the rhythm patterns, rhythm_pattern.h); the log levels of the bands between 60 Hz and 2 kHz are kept per frame (quantized to
// 8 bits) as tonal_levels, whose changes between beats reveal chord changes at bar starts.
// Departure from the paper: 100 frames/s (the paper uses 200) is enough for beats.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace cadence::audio {

struct OnsetOptions {
  double frames_per_s = 100.0;     // target frame rate, in [50, 400]
  double window_s = 0.046;         // STFT window length in s (rounded to a power-of-two size), [0.01, 0.2]
  double min_hz = 30.0;            // lowest filterbank band centre, Hz, > 0
  double max_hz = 16000.0;         // highest band centre, Hz (capped at 0.45 * analysis rate)
  int bands_per_octave = 12;       // filterbank resolution, [1, 48]
  double log_gain = 1.0e5;         // log compression factor (see 4.), > 0
  int max_filter_bands = 3;        // width of the frequency maximum filter in bands (odd, >= 1)
  int diff_frames = 1;             // frame distance of the difference, >= 1
  double low_band_max_hz = 200.0;  // upper edge of the bass envelope, Hz
};

// An onset (novelty) envelope: values[i] belongs to time i / frames_per_s.
struct OnsetEnvelope {
  double frames_per_s = 0.0;       // frames per second (> 0 for a valid envelope)
  std::vector<double> values{};    // onset strength per frame, >= 0, normalized (std 1 unless silent)
  std::vector<double> low_values{};  // same for the bass bands only; may be empty (e.g. user-supplied)
  std::vector<double> mid_values{};  // same for the bands from low_band_max_hz to 2 kHz; may be empty
  std::vector<double> high_values{};  // same for the bands above 2 kHz; may be empty
  double flux_scale = 0.0;         // the standard deviation values were divided by (log10 level rises
                                   // summed over bands): values * flux_scale tells real onsets from the
                                   // leakage flicker of a steady tone. 0 = unknown (user-supplied envelope)
  int tonal_band_count = 0;        // bands per frame in tonal_levels (0 = none)
  std::vector<std::uint8_t> tonal_levels{};  // frames x tonal_band_count, row-major: round(40 * log10(1 +
                                           // log_gain * m)) of the 60 Hz - 2 kHz bands; may be empty
  double time_s(std::size_t frame) const { return static_cast<double>(frame) / frames_per_s; }
};

// Streaming computation for files of any length: push() blocks of mono samples, then finish().
// Throws ParameterError naming the option for bad options or a sample rate outside 8-192 kHz.
class OnsetProcessor {
public:
  OnsetProcessor(double sample_rate_hz, const OnsetOptions& options = {});
  ~OnsetProcessor();
  OnsetProcessor(const OnsetProcessor&) = delete;
  OnsetProcessor& operator=(const OnsetProcessor&) = delete;

  void push(std::span<const float> mono);
  OnsetEnvelope finish();          // call once
  double analysis_rate_hz() const;  // sample rate after decimation
  int fft_size() const;
  int hop_length_samples() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whole-signal convenience.
OnsetEnvelope onset_strength(std::span<const float> mono, double sample_rate_hz, const OnsetOptions& options = {});

// Validates a user-supplied envelope: ParameterError if frames_per_s <= 0, values contain a negative or
// non-finite number, low_values is non-empty with a different length, or tonal_levels does not hold
// values.size() x tonal_band_count entries. The same length rule holds for mid_values and high_values.
void validate_envelope(const OnsetEnvelope& envelope);

// Largest value of an envelope v (frames at frames_per_s) within +-reach frames of time t_s; 0 outside it.
double envelope_peak_near(const std::vector<double>& v, double frames_per_s, double t_s, long reach);

}  // namespace cadence::audio
