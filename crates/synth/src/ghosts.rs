//! A synthetic recording as one marker file, ghost points included.

use handpose_markers::{MarkerSequence, SequenceError};

use crate::Synthetic;

impl Synthetic {
    /// The recording as one marker file: the labeled markers, then `ghost_01`... columns
    /// holding each frame's ghost points, so that tracking the file as anonymous point sets
    /// sees the same points as [`Synthetic::unlabeled`]. Without ghosts, [`Synthetic::labeled`].
    pub fn with_ghost_columns(&self) -> Result<MarkerSequence, SequenceError> {
        let ghosts = self
            .unlabeled_truth
            .iter()
            .map(|l| l.iter().filter(|x| x.is_none()).count())
            .max()
            .unwrap_or(0);
        if ghosts == 0 {
            return Ok(self.labeled.clone());
        }
        let width = self.labeled.marker_count() + ghosts;
        let mut names = self.labeled.names().to_vec();
        let digits = ghosts.to_string().len().max(2);
        names.extend((1..=ghosts).map(|g| format!("ghost_{g:0digits$}")));
        let mut samples = Vec::with_capacity(self.labeled.frame_count() * width);
        for k in 0..self.labeled.frame_count() {
            samples.extend_from_slice(self.labeled.frame(k));
            let mut g: Vec<Option<[f64; 3]>> = self.unlabeled[k]
                .iter()
                .zip(&self.unlabeled_truth[k])
                .filter(|(_, l)| l.is_none())
                .map(|(p, _)| Some(*p))
                .collect();
            g.resize(ghosts, None);
            samples.extend(g);
        }
        MarkerSequence::from_samples(names, self.labeled.rate_hz(), samples)
    }
}

#[cfg(test)]
mod tests {
    use handpose_kinematics::{HandModel, MarkerSet, Side};

    use crate::{SynthParams, generate};

    #[test]
    fn ghost_columns_hold_each_frames_ghost_points() {
        let set = MarkerSet::builtin("lien7").unwrap();
        let params = SynthParams {
            seed: 5,
            frames: 40,
            ghosts: 3,
            ..SynthParams::default()
        };
        let rec = generate(&HandModel::average(Side::Right), &set, &params).unwrap();
        let seq = rec.with_ghost_columns().unwrap();
        let n = set.markers.len();
        assert!(seq.marker_count() > n);
        assert_eq!(seq.names()[n], "ghost_01");
        for k in 0..seq.frame_count() {
            assert_eq!(&seq.frame(k)[..n], rec.labeled.frame(k));
            if k == 0 {
                continue; // frame 0 is the labeled one, without ghosts
            }
            let mut got: Vec<[f64; 3]> = seq.frame(k).iter().flatten().copied().collect();
            let mut want = rec.unlabeled[k].clone();
            got.sort_by(|a, b| a.partial_cmp(b).unwrap());
            want.sort_by(|a, b| a.partial_cmp(b).unwrap());
            assert_eq!(got, want, "frame {k}");
        }
        let none = SynthParams {
            ghosts: 0,
            ..params
        };
        let rec = generate(&HandModel::average(Side::Right), &set, &none).unwrap();
        assert_eq!(rec.with_ghost_columns().unwrap(), rec.labeled);
    }
}
