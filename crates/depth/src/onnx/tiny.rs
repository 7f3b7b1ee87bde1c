//! A tiny ONNX depth model written from Rust (about 300 bytes), so tests and benchmarks run
//! the real ONNX path through both backends without downloading anything.
//!
//! Graph (opset 13): `image` float32 `[1, 3, H, W]` → ReduceMean over channels (keepdims 0)
//! → ×2 → +0.5 → `depth` `[1, H, W]`. So `depth = 2·mean_c(image) + 0.5`.

use prost::Message;
use tract_onnx::pb::attribute_proto::AttributeType;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, TensorProto,
    TensorShapeProto, TypeProto, ValueInfoProto, type_proto,
};

/// The tiny model's scale.
pub const TINY_SCALE: f32 = 2.0;
/// The tiny model's offset.
pub const TINY_OFFSET: f32 = 0.5;

/// The tiny model; `static_hw` fixes the input height and width, `None` leaves them dynamic
/// (symbols `height`, `width`), as most depth exports do.
pub fn tiny_model(static_hw: Option<(i64, i64)>) -> Vec<u8> {
    let (h, w) = match static_hw {
        Some((h, w)) => (Dim::Fixed(h), Dim::Fixed(w)),
        None => (Dim::Named("height"), Dim::Named("width")),
    };
    build(
        "image",
        &[Dim::Fixed(1), Dim::Fixed(3), h, w],
        &[Dim::Fixed(1), h, w],
    )
}

/// How a variant of the tiny model hands back its depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TinyOutput {
    /// `depth` shaped `[H, W]`.
    Plain,
    /// `depth` shaped `[1, H, W]` (what [`tiny_model`] gives).
    Batched,
    /// `depth` shaped `[1, 1, H, W]`.
    Channel,
    /// Depth Pro's pair: `predicted_inverse_depth` `[1, H, W]` (the tiny formula read as
    /// inverse depth) and `focallength_px`, a one-element tensor holding this value.
    InverseDepthFocal(f32),
    /// The same with `fov_deg`, the horizontal field of view in degrees, instead.
    InverseDepthFov(f32),
}

/// The tiny model (dynamic H, W) with its depth output in one of the forms depth exports use,
/// so the output handling is tested on real ONNX graphs with known values.
pub fn tiny_model_with(output: TinyOutput) -> Vec<u8> {
    let (h, w) = (Dim::Named("height"), Dim::Named("width"));
    let input = [Dim::Fixed(1), Dim::Fixed(3), h, w];
    let reduce = |axes: Vec<i64>, keep: i64| {
        let axes = AttributeProto {
            name: "axes".into(),
            r#type: AttributeType::Ints as i32,
            ints: axes,
            ..Default::default()
        };
        let keepdims = AttributeProto {
            name: "keepdims".into(),
            r#type: AttributeType::Int as i32,
            i: keep,
            ..Default::default()
        };
        node("ReduceMean", &["image"], "mean", vec![axes, keepdims])
    };
    let (first, depth_name, out_dims): (NodeProto, &str, Vec<Dim>) = match output {
        TinyOutput::Plain => (reduce(vec![0, 1], 0), "depth", vec![h, w]),
        TinyOutput::Batched => (reduce(vec![1], 0), "depth", vec![Dim::Fixed(1), h, w]),
        TinyOutput::Channel => (
            reduce(vec![1], 1),
            "depth",
            vec![Dim::Fixed(1), Dim::Fixed(1), h, w],
        ),
        TinyOutput::InverseDepthFocal(_) | TinyOutput::InverseDepthFov(_) => (
            reduce(vec![1], 0),
            "predicted_inverse_depth",
            vec![Dim::Fixed(1), h, w],
        ),
    };
    let mut nodes = vec![
        first,
        node("Mul", &["mean", "scale"], "scaled", vec![]),
        node("Add", &["scaled", "offset"], depth_name, vec![]),
    ];
    let mut initializer = vec![scalar("scale", TINY_SCALE), scalar("offset", TINY_OFFSET)];
    let mut outputs = vec![value_info(depth_name, &out_dims)];
    let second = match output {
        TinyOutput::InverseDepthFocal(v) => Some(("focallength_px", v)),
        TinyOutput::InverseDepthFov(v) => Some(("fov_deg", v)),
        _ => None,
    };
    if let Some((name, v)) = second {
        let mut t = scalar("second_value", v);
        t.dims = vec![1];
        initializer.push(t);
        nodes.push(node("Identity", &["second_value"], name, vec![]));
        outputs.push(value_info(name, &[Dim::Fixed(1)]));
    }
    model(GraphProto {
        name: "agrivln-tiny-depth".into(),
        node: nodes,
        initializer,
        input: vec![value_info("image", &input)],
        output: outputs,
        ..Default::default()
    })
}

/// A model like the tiny one with a different image input (for the input-mismatch errors).
pub fn model_with_input(name: &str, dims: &[i64]) -> Vec<u8> {
    let dims: Vec<Dim> = dims.iter().map(|&d| Dim::Fixed(d)).collect();
    let mut out = dims.clone();
    if out.len() > 1 {
        out.remove(1);
    }
    build(name, &dims, &out)
}

/// Writes the tiny model (dynamic H, W) to `path` with its scale weight in an external data
/// file `{file name}_data` beside it, the way large exports (Depth Pro) store their weights.
pub fn write_with_external_data(path: &std::path::Path) -> std::io::Result<()> {
    let data_name = format!(
        "{}_data",
        path.file_name().unwrap_or_default().to_string_lossy()
    );
    let mut model = ModelProto::decode(tiny_model(None).as_slice()).expect("own model decodes");
    let graph = model.graph.as_mut().expect("own model has a graph");
    let scale = graph
        .initializer
        .iter_mut()
        .find(|t| t.name == "scale")
        .expect("own model has a scale");
    let entry = |k: &str, v: String| tract_onnx::pb::StringStringEntryProto {
        key: k.into(),
        value: v,
    };
    scale.float_data.clear();
    scale.data_location = Some(tract_onnx::pb::tensor_proto::DataLocation::External as i32);
    scale.external_data = vec![
        entry("location", data_name.clone()),
        entry("offset", "0".into()),
        entry("length", "4".into()),
    ];
    std::fs::write(path.with_file_name(&data_name), TINY_SCALE.to_le_bytes())?;
    std::fs::write(path, model.encode_to_vec())
}

#[derive(Debug, Clone, Copy)]
enum Dim {
    Fixed(i64),
    Named(&'static str),
}

fn value_info(name: &str, dims: &[Dim]) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| Dimension {
            denotation: String::new(),
            value: Some(match d {
                Dim::Fixed(v) => dimension::Value::DimValue(*v),
                Dim::Named(s) => dimension::Value::DimParam((*s).into()),
            }),
        })
        .collect();
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            denotation: String::new(),
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: 1,
                shape: Some(TensorShapeProto { dim }),
            })),
        }),
        ..Default::default()
    }
}

fn scalar(name: &str, v: f32) -> TensorProto {
    TensorProto {
        name: name.into(),
        data_type: 1,
        float_data: vec![v],
        ..Default::default()
    }
}

fn node(op: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> NodeProto {
    NodeProto {
        op_type: op.into(),
        name: output.into(),
        input: inputs.iter().map(|s| (*s).into()).collect(),
        output: vec![output.into()],
        attribute,
        ..Default::default()
    }
}

fn build(input: &str, in_dims: &[Dim], out_dims: &[Dim]) -> Vec<u8> {
    let axes = AttributeProto {
        name: "axes".into(),
        r#type: AttributeType::Ints as i32,
        ints: vec![1],
        ..Default::default()
    };
    let keepdims = AttributeProto {
        name: "keepdims".into(),
        r#type: AttributeType::Int as i32,
        i: 0,
        ..Default::default()
    };
    let graph = GraphProto {
        name: "agrivln-tiny-depth".into(),
        node: vec![
            node("ReduceMean", &[input], "mean", vec![axes, keepdims]),
            node("Mul", &["mean", "scale"], "scaled", vec![]),
            node("Add", &["scaled", "offset"], "depth", vec![]),
        ],
        initializer: vec![scalar("scale", TINY_SCALE), scalar("offset", TINY_OFFSET)],
        input: vec![value_info(input, in_dims)],
        output: vec![value_info("depth", out_dims)],
        ..Default::default()
    };
    model(graph)
}

fn model(graph: GraphProto) -> Vec<u8> {
    ModelProto {
        ir_version: 7,
        producer_name: "agrivln".into(),
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: 13,
        }],
        graph: Some(graph),
        ..Default::default()
    }
    .encode_to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_tiny_and_decodes() {
        let b = tiny_model(None);
        assert!(b.len() < 1024, "{} bytes", b.len());
        let m = ModelProto::decode(b.as_slice()).unwrap();
        assert_eq!(m.graph.unwrap().node.len(), 3);
    }
}
