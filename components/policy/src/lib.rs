//! Global policy: TriHelper's Collision, Exploration and Detection Helpers, language frontier scoring, baselines.
