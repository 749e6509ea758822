# cadence_audio: decoding (libsndfile), STFT (KissFFT), onset envelope, tempo, beats.
