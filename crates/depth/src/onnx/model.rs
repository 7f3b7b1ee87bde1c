//! Loading an ONNX file: recognising it, checking its image input against the preset, and
//! fixing dynamic input dims to the preset size (tract needs static shapes).

use std::path::{Path, PathBuf};

use prost::Message;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};
use tract_onnx::pb::type_proto;
use tract_onnx::pb::{ModelProto, TensorShapeProto, ValueInfoProto};

use crate::preset::Preset;

/// ONNX `FLOAT` element type.
const ONNX_FLOAT: i32 = 1;

/// Why a model file cannot be used; each variant prints one sentence naming the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// No file at the path.
    #[error(
        "{path}: model file not found; pass --model with the path of an .onnx file exported for the {preset} preset"
    )]
    Missing {
        /// The path given.
        path: PathBuf,
        /// The preset in use.
        preset: String,
    },
    /// The file is not an ONNX protobuf.
    #[error(
        "{path}: not an ONNX model (expected a binary ONNX ModelProto with a graph, found {found}); export the network with torch.onnx.export or download the .onnx file"
    )]
    NotOnnx {
        /// The file.
        path: PathBuf,
        /// What the bytes look like.
        found: String,
    },
    /// The image input does not fit the preset.
    #[error(
        "{path}: the model's input does not fit the {preset} preset (expected {expected}, found {found}); choose the preset matching the export or use --preset custom with --input-name/--input-size"
    )]
    InputMismatch {
        /// The file.
        path: PathBuf,
        /// The preset in use.
        preset: String,
        /// What the preset expects.
        expected: String,
        /// What the model declares.
        found: String,
    },
    /// The file cannot be read.
    #[error("{path}: cannot read the model file ({reason})")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        reason: String,
    },
}

/// A model ready to hand to a backend: its bytes with the input size fixed.
#[derive(Debug, Clone)]
pub struct PreparedModel {
    /// The file it came from.
    pub path: PathBuf,
    /// Serialised ModelProto with static input dims.
    pub bytes: Vec<u8>,
    /// The image input's name.
    pub input_name: String,
    /// The network input `[height, width]` (the model's own when static, else the preset's).
    pub input_size: [usize; 2],
    /// Output names in graph order.
    pub outputs: Vec<String>,
    /// Weights live in files beside the model (ONNX external data, e.g. `model.onnx_data`),
    /// so the backend must load from a file in the model's folder, not from memory.
    pub(crate) external_data: bool,
}

/// Reads, recognises, checks and rewrites a model for `preset`.
pub fn load_model(path: &Path, preset: &Preset) -> Result<PreparedModel, ModelError> {
    if !path.exists() {
        return Err(ModelError::Missing {
            path: path.to_path_buf(),
            preset: preset.name.clone(),
        });
    }
    let bytes =
        agrivln_core::fsio::read_bytes(path, agrivln_core::fsio::FileKind::Model).map_err(|e| {
            ModelError::Unreadable {
                path: path.to_path_buf(),
                reason: e.what,
            }
        })?;
    let not_onnx = |found: String| ModelError::NotOnnx {
        path: path.to_path_buf(),
        found,
    };
    let mut model =
        ModelProto::decode(bytes.as_slice()).map_err(|_| not_onnx(describe_bytes(&bytes)))?;
    // Arbitrary bytes sometimes decode as a protobuf of unknown fields: insist on the
    // parts every ONNX model has.
    let Some(graph) = model
        .graph
        .as_mut()
        .filter(|g| !g.node.is_empty() && model.ir_version > 0)
    else {
        return Err(not_onnx(describe_bytes(&bytes)));
    };
    let initializers: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let real_inputs: Vec<usize> = (0..graph.input.len())
        .filter(|&i| !initializers.contains(&graph.input[i].name.as_str()))
        .collect();
    let mismatch = |expected: String, found: String| ModelError::InputMismatch {
        path: path.to_path_buf(),
        preset: preset.name.clone(),
        expected,
        found,
    };
    let names: Vec<String> = real_inputs
        .iter()
        .map(|&i| graph.input[i].name.clone())
        .collect();
    let chosen = if preset.input_names.is_empty() {
        if real_inputs.len() != 1 {
            return Err(mismatch(
                "exactly one input".into(),
                format!("{} inputs ({})", names.len(), quote_list(&names)),
            ));
        }
        real_inputs[0]
    } else {
        *real_inputs
            .iter()
            .find(|&&i| preset.input_names.contains(&graph.input[i].name))
            .ok_or_else(|| {
                mismatch(
                    format!("an input named {}", or_list(&preset.input_names)),
                    format!("inputs {}", quote_list(&names)),
                )
            })?
    };
    let input = &mut graph.input[chosen];
    let input_name = input.name.clone();
    let input_size = fix_image_input(input, preset).map_err(|(expected, found)| {
        mismatch(expected, format!("input \"{input_name}\" {found}"))
    })?;
    // Shapes elsewhere may still name the old symbols; let the backend infer them instead.
    graph.value_info.retain(dims_static);
    for out in &mut graph.output {
        if !dims_static(out) {
            if let Some(type_proto::Value::TensorType(t)) =
                out.r#type.as_mut().and_then(|t| t.value.as_mut())
            {
                t.shape = None;
            }
        }
    }
    let outputs = graph.output.iter().map(|o| o.name.clone()).collect();
    let external_data = graph
        .initializer
        .iter()
        .any(|t| !t.external_data.is_empty());
    Ok(PreparedModel {
        external_data,
        path: path.to_path_buf(),
        bytes: model.encode_to_vec(),
        input_name,
        input_size,
        outputs,
    })
}

/// Checks an image input (float, `[1, 3, H, W]` with any of the dims dynamic) and makes
/// every dim static; returns `[H, W]` or (expected, found) descriptions.
fn fix_image_input(
    input: &mut ValueInfoProto,
    preset: &Preset,
) -> Result<[usize; 2], (String, String)> {
    let expected = format!(
        "a float32 tensor [1, 3, H, W] (H×W {}×{} if dynamic)",
        preset.height, preset.width
    );
    let Some(type_proto::Value::TensorType(t)) =
        input.r#type.as_mut().and_then(|t| t.value.as_mut())
    else {
        return Err((expected, "is not a tensor".into()));
    };
    if t.elem_type != ONNX_FLOAT {
        return Err((
            expected,
            format!("has element type {}", elem_name(t.elem_type)),
        ));
    }
    let shape = t.shape.get_or_insert_with(TensorShapeProto::default);
    let dims: Vec<Option<i64>> = shape.dim.iter().map(dim_value).collect();
    let shown = show_dims(&dims);
    if dims.len() != 4 {
        return Err((expected, format!("has rank {} {shown}", dims.len())));
    }
    if let Some(c) = dims[1].filter(|&c| c != 3) {
        return Err((expected, format!("has {c} channels {shown}")));
    }
    if let Some(b) = dims[0].filter(|&b| b != 1) {
        return Err((expected, format!("has batch size {b} {shown}")));
    }
    let h = dims[2].filter(|&v| v > 0).unwrap_or(preset.height as i64);
    let w = dims[3].filter(|&v| v > 0).unwrap_or(preset.width as i64);
    for (d, v) in shape.dim.iter_mut().zip([1, 3, h, w]) {
        d.value = Some(dimension::Value::DimValue(v));
    }
    Ok([h as usize, w as usize])
}

fn dim_value(d: &Dimension) -> Option<i64> {
    match d.value {
        Some(dimension::Value::DimValue(v)) if v > 0 => Some(v),
        _ => None,
    }
}

fn dims_static(v: &ValueInfoProto) -> bool {
    match v.r#type.as_ref().and_then(|t| t.value.as_ref()) {
        Some(type_proto::Value::TensorType(t)) => t
            .shape
            .as_ref()
            .is_none_or(|s| s.dim.iter().all(|d| dim_value(d).is_some())),
        None => true,
    }
}

fn show_dims(dims: &[Option<i64>]) -> String {
    let parts: Vec<String> = dims
        .iter()
        .map(|d| d.map_or_else(|| "?".to_string(), |v| v.to_string()))
        .collect();
    format!("[{}]", parts.join(", "))
}

fn elem_name(t: i32) -> String {
    match t {
        1 => "float32".into(),
        10 => "float16".into(),
        11 => "float64".into(),
        2 => "uint8".into(),
        7 => "int64".into(),
        other => format!("#{other}"),
    }
}

fn quote_list(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn or_list(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(" or ")
}

/// A few words on what a non-ONNX file looks like, for the error message.
fn describe_bytes(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "an empty file".into();
    }
    let head = &bytes[..bytes.len().min(512)];
    if head.starts_with(b"PK\x03\x04") {
        return "a zip archive (a PyTorch checkpoint or npz?)".into();
    }
    if head.starts_with(b"\x89PNG") || head.starts_with(b"\xFF\xD8") {
        return "an image".into();
    }
    if head.starts_with(b"version https://git-lfs") {
        return "a Git LFS pointer (run git lfs pull)".into();
    }
    let text = head
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    if text {
        "text".into()
    } else {
        format!("{} bytes that do not parse as one", bytes.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::onnx::tiny;

    fn preset() -> Preset {
        Preset::builtin("depth-anything-v2").unwrap()
    }

    #[test]
    fn fixes_dynamic_dims_to_the_preset() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("tiny.onnx");
        std::fs::write(&p, tiny::tiny_model(None)).unwrap();
        let m = load_model(&p, &preset()).unwrap();
        assert_eq!(m.input_name, "image");
        assert_eq!(m.input_size, [518, 924]);
        assert_eq!(m.outputs, ["depth"]);
        // A static model keeps its own size.
        std::fs::write(&p, tiny::tiny_model(Some((28, 42)))).unwrap();
        assert_eq!(load_model(&p, &preset()).unwrap().input_size, [28, 42]);
    }

    #[test]
    fn names_each_bad_model() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.onnx");
        let e = load_model(&missing, &preset()).unwrap_err();
        assert!(matches!(e, ModelError::Missing { .. }));
        assert!(e.to_string().contains("model file not found"), "{e}");

        let text = dir.path().join("model.onnx");
        std::fs::write(&text, "this is not a model\n").unwrap();
        let e = load_model(&text, &preset()).unwrap_err().to_string();
        assert!(
            e.contains("not an ONNX model") && e.contains("found text"),
            "{e}"
        );

        let wrong = dir.path().join("wrong.onnx");
        std::fs::write(&wrong, tiny::model_with_input("x", &[1, 3, 8, 8])).unwrap();
        let e = load_model(&wrong, &preset()).unwrap_err().to_string();
        assert!(
            e.contains("an input named \"image\"") && e.contains("inputs \"x\""),
            "{e}"
        );

        std::fs::write(&wrong, tiny::model_with_input("image", &[1, 1, 8, 8])).unwrap();
        let e = load_model(&wrong, &preset()).unwrap_err().to_string();
        assert!(e.contains("has 1 channels"), "{e}");

        std::fs::write(&wrong, tiny::model_with_input("image", &[3, 8, 8])).unwrap();
        let e = load_model(&wrong, &preset()).unwrap_err().to_string();
        assert!(e.contains("has rank 3"), "{e}");
    }
}
