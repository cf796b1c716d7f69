//! Hand-model files in RON (`fixtures/models/*.ron`; the text form `handpose model`
//! prints): the schema of `MODEL.json`'s `model` section in RON syntax.
//!
//! [`parse`] is path-less and returns a [`ModelRonError`]; [`to_string`] writes what
//! [`parse`] reads back to the same model, bit for bit.

use handpose_kinematics::HandModel;

pub use crate::error::ModelRonError;
use crate::model_json::ModelSchema;

/// Parses and validates a model from RON text.
pub fn parse(text: &str) -> Result<HandModel, ModelRonError> {
    let model: HandModel = ron::from_str::<ModelSchema>(text)
        .map_err(|e| ModelRonError::Syntax(e.to_string()))?
        .into();
    model.validate()?;
    Ok(model)
}

/// The model as RON text (pretty-printed, without the comments of a shipped file).
#[must_use]
pub fn to_string(model: &HandModel) -> String {
    // Plain structs of finite floats and strings always serialise; map the impossible anyway.
    ron::ser::to_string_pretty(&ModelSchema::from(model), ron::ser::PrettyConfig::default())
        .unwrap_or_else(|e| format!("// could not serialise: {e}"))
}

#[cfg(test)]
mod tests {
    use handpose_kinematics::model::DEFAULT_MODEL_RON;
    use handpose_kinematics::{Digit, Side};

    use super::*;

    #[test]
    fn the_shipped_file_is_the_compiled_in_default_model() {
        assert_eq!(
            parse(DEFAULT_MODEL_RON).unwrap(),
            HandModel::average_right()
        );
    }

    #[test]
    fn models_round_trip_through_ron() {
        let mut m = HandModel::average(Side::Left);
        m.set_scale(Digit::Ring, 0.93, 1.07).unwrap();
        assert_eq!(parse(&to_string(&m)).unwrap(), m);
    }

    #[test]
    fn bad_text_and_bad_models_say_so() {
        let e = parse("HandModel(").unwrap_err().to_string();
        assert!(e.starts_with("cannot parse model RON: "), "{e}");
        let e = parse("MarkerSet(name: \"x\")").unwrap_err().to_string();
        assert!(e.starts_with("cannot parse model RON: "), "{e}");
        let mut m = HandModel::average_right();
        m.digits.ring.links_mm.1 = -3.0;
        let e = parse(&to_string(&m)).unwrap_err().to_string();
        assert!(e.contains("ring") && e.contains("links_mm"), "{e}");
    }
}
