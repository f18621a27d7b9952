//! OpenEXR files: float32 R, G, B, A (premultiplied, as OpenEXR defines it) and Z (the
//! distance along the ray, +∞ where there is none), metadata as header text attributes.
//!
//! Metadata: one custom attribute of type `string` per (key, value), name = key, both
//! stored as UTF-8 bytes. Compression is ZIP (lossless), so values read back bit-exact.

use super::{check_metadata, FilmError, Image};
use ::exr::meta::attribute::{AttributeValue, Text};
use ::exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, LayerAttributes, ReadChannels, ReadLayers,
    SmallVec, WritableImage,
};
use std::path::Path;

/// Writes `image` as a single-layer scan-line EXR with channels R, G, B, A, Z (float32)
/// and `metadata` as string attributes.
pub fn write_exr(
    path: impl AsRef<Path>,
    image: &Image,
    metadata: &[(String, String)],
) -> Result<(), FilmError> {
    let path = path.as_ref();
    image.check_consistent()?;
    check_metadata(path, metadata)?;
    let plane = |c: usize| -> Vec<f32> { image.rgba.iter().map(|p| p[c]).collect() };
    let channel = |name: &str, data: Vec<f32>| AnyChannel::new(name, FlatSamples::F32(data));
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        channel("R", plane(0)),
        channel("G", plane(1)),
        channel("B", plane(2)),
        channel("A", plane(3)),
        channel("Z", image.depth.clone()),
    ]));
    let mut attributes = LayerAttributes::default();
    for (key, value) in metadata {
        attributes.other.insert(
            Text::from_slice_unchecked(key.as_bytes()),
            AttributeValue::Text(Text::from_slice_unchecked(value.as_bytes())),
        );
    }
    let size = (image.width as usize, image.height as usize);
    let layer = ::exr::image::Layer::new(size, attributes, Encoding::SMALL_LOSSLESS, channels);
    ::exr::image::Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| exr_error(path, "writing", e))
}

/// Reads the first layer of an EXR: R, G, B (required), A (1 if absent) and Z (+∞ if
/// absent) as float32, and its string attributes that are not standard ones, sorted by
/// key. RGB is taken as premultiplied, as OpenEXR defines it.
pub fn read_exr(path: impl AsRef<Path>) -> Result<(Image, Vec<(String, String)>), FilmError> {
    let path = path.as_ref();
    let exr_image = ::exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_error(path, "reading", e))?;
    let layer = &exr_image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let (Ok(w), Ok(h)) = (u32::try_from(width), u32::try_from(height)) else {
        return Err(FilmError::format(path, "EXR larger than 2³² pixels a side"));
    };
    let find = |name: &str| -> Option<Vec<f32>> {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.as_slice() == name.as_bytes())
            .map(|c| c.sample_data.values_as_f32().collect())
    };
    let n = width * height;
    let mut planes = Vec::with_capacity(5);
    for name in ["R", "G", "B"] {
        let plane = find(name).ok_or_else(|| {
            FilmError::format(
                path,
                format!("EXR has no channel \"{name}\" (want R, G, B)"),
            )
        })?;
        planes.push(plane);
    }
    planes.push(find("A").unwrap_or_else(|| vec![1.0; n]));
    let depth = find("Z").unwrap_or_else(|| vec![f32::INFINITY; n]);
    if planes.iter().any(|p| p.len() != n) || depth.len() != n {
        return Err(FilmError::format(
            path,
            "EXR channels are subsampled (not supported)",
        ));
    }
    let rgba = (0..n)
        .map(|k| [planes[0][k], planes[1][k], planes[2][k], planes[3][k]])
        .collect();
    let image = Image {
        width: w,
        height: h,
        rgba,
        depth,
    };

    let mut metadata: Vec<(String, String)> = layer
        .attributes
        .other
        .iter()
        .chain(exr_image.attributes.other.iter())
        .filter_map(|(name, value)| match value {
            AttributeValue::Text(text) => Some((
                String::from_utf8_lossy(name.as_slice()).into_owned(),
                String::from_utf8_lossy(text.as_slice()).into_owned(),
            )),
            _ => None,
        })
        .collect();
    metadata.sort();
    Ok((image, metadata))
}

fn exr_error(path: &Path, doing: &str, e: ::exr::error::Error) -> FilmError {
    match e {
        ::exr::error::Error::Io(source) => FilmError::io(path, source),
        other => FilmError::format(path, format!("{doing} EXR: {other}")),
    }
}
