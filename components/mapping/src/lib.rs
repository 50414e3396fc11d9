//! Semantic map (n+5 channels), depth projection and frontier extraction with cost-utility scores.
