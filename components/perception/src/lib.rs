//! Perception stage: the Segmenter interface and the simulated detector sensor model.
