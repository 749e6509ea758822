# cadence_sync: segments, time warping, blending, dance planning, alignment metrics, reports.
