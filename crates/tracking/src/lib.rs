//! Streaming hand tracking through occlusion: path-coherence identification, wrist fit, prediction.
