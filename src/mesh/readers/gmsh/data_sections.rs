//! The Gmsh post-processing sections `$NodeData`, `$ElementData` and `$ElementNodeData`:
//! parsing, the tag → index map, and grouping by field and time step.

use super::cursor::{parse_f64, parse_i64, parse_u64, Cursor};
use crate::mesh::error::check_count_fits;
use crate::mesh::LoadError;
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DataKind {
    Node,
    Element,
    ElementNode,
}

impl DataKind {
    fn section(self) -> &'static str {
        match self {
            DataKind::Node => "$NodeData",
            DataKind::Element => "$ElementData",
            DataKind::ElementNode => "$ElementNodeData",
        }
    }
}

pub(super) struct DataSection {
    pub(super) kind: DataKind,
    pub(super) name: String,
    time: f64,
    pub(super) step: i64,
    partition: i64,
    pub(super) components: usize,
    /// Node or element tag of each entry.
    pub(super) tags: Vec<u64>,
    /// `$ElementNodeData`: nodes per entry (values are `nodes × components`).
    pub(super) per_entry: Vec<usize>,
    pub(super) values: Vec<f64>,
    /// `$NodeData "speed"`, for errors found when the data is mapped.
    pub(super) place: String,
}

/// Reads the body of one data section: after its `$Name` line, up to its `$EndName`.
pub(super) fn read_data(c: &mut Cursor<'_>, kind: DataKind) -> Result<DataSection, LoadError> {
    // The tag header is text, one tag a line, even in binary files.
    let bin = c.bin.take();
    let header = read_data_header(c, kind);
    c.bin = bin;
    let (name, time, ints) = header?;
    c.section = format!("{} \"{name}\"", kind.section());
    if ints.len() < 3 {
        return Err(c.fail(format!(
            "{} integer tags, expected at least 3 (time step, components, entries)",
            ints.len()
        )));
    }
    let step = ints[0];
    let components = ints[1];
    let entries = ints[2];
    let partition = ints.get(3).copied().unwrap_or(0);
    if !(1..=1024).contains(&components) {
        return Err(c.fail(format!(
            "{components} components per value (1 to 1024 allowed)"
        )));
    }
    let components = components as usize;
    let entries =
        u64::try_from(entries).map_err(|_| c.fail(format!("entry count {entries} is negative")))?;
    if bin.is_some() {
        c.end_of_line()?;
    }
    // Fewest bytes an entry takes: a tag (and node count) and its values.
    let fixed = if kind == DataKind::ElementNode { 2 } else { 1 };
    let min_each = match bin {
        None => 2 * (fixed + components as u64),
        Some(_) => 4 * fixed + 8 * components as u64,
    };
    let place = c.place();
    let entries = check_count_fits(c.err, &place, "entry", entries, min_each, c.remaining())?;
    let mut d = DataSection {
        kind,
        name,
        time,
        step,
        partition,
        components,
        tags: Vec::with_capacity(entries),
        per_entry: Vec::new(),
        values: Vec::with_capacity(if kind == DataKind::ElementNode {
            entries
        } else {
            entries * components
        }),
        place: c.section.clone(),
    };
    let tag_what = if kind == DataKind::Node {
        "a node tag"
    } else {
        "an element tag"
    };
    for _ in 0..entries {
        d.tags.push(c.data_tag(tag_what)?);
        let nodes = if kind == DataKind::ElementNode {
            let n = c.data_tag("a node count")?;
            // No element has more than 1000 nodes; refuse before reading that many values.
            if n > 1000 {
                return Err(c.fail(format!("{n} nodes per element (at most 1000)")));
            }
            d.per_entry.push(n as usize);
            n as usize
        } else {
            1
        };
        for _ in 0..nodes * components {
            d.values.push(c.f64("a value")?);
        }
    }
    Ok(d)
}

/// String tags (name first), real tags (time first), integer tags.
fn read_data_header(
    c: &mut Cursor<'_>,
    kind: DataKind,
) -> Result<(String, f64, Vec<i64>), LoadError> {
    let n_strings = c.text("the number of string tags", parse_u64)?;
    let mut name = String::new();
    for i in 0..n_strings {
        c.skip_ws();
        let s = if c.b.get(c.pos) == Some(&b'"') {
            let start = c.pos + 1;
            let len = c.b[start..]
                .iter()
                .position(|&b| b == b'"' || b == b'\n')
                .filter(|&l| c.b[start + l] == b'"')
                .ok_or_else(|| c.fail("a string tag without its closing quote"))?;
            c.pos = start + len + 1;
            &c.b[start..start + len]
        } else {
            c.token().unwrap_or_default()
        };
        if i == 0 {
            name = String::from_utf8_lossy(s).into_owned();
        }
    }
    if name.is_empty() {
        name = format!("{} field", kind.section());
    }
    c.section = format!("{} \"{name}\"", kind.section());
    let n_reals = c.text("the number of real tags", parse_u64)?;
    let mut time = 0.0;
    for i in 0..n_reals {
        let v = c.text("a real tag", parse_f64)?;
        if i == 0 {
            time = v;
        }
    }
    let n_ints = c.text("the number of integer tags", parse_u64)?;
    if n_ints > 64 {
        return Err(c.fail(format!("{n_ints} integer tags (at most 64 expected)")));
    }
    let mut ints = Vec::with_capacity(n_ints as usize);
    for _ in 0..n_ints {
        ints.push(c.text("an integer tag", parse_i64)?);
    }
    Ok((name, time, ints))
}

/// Tag → index, dense when the tags span little more than their count.
pub(super) enum TagMap {
    Dense { min: u64, index: Vec<u32> },
    Sparse(HashMap<u64, u32>),
}

impl TagMap {
    /// Fails with the repeated tag and its two positions.
    pub(super) fn new(tags: &[u64]) -> Result<TagMap, (u64, usize, usize)> {
        let (Some(&min), Some(&max)) = (tags.iter().min(), tags.iter().max()) else {
            return Ok(TagMap::Dense {
                min: 0,
                index: Vec::new(),
            });
        };
        let span = max - min;
        if span <= 2 * tags.len() as u64 + 1024 {
            let mut index = vec![u32::MAX; span as usize + 1];
            for (i, &t) in tags.iter().enumerate() {
                let slot = &mut index[(t - min) as usize];
                if *slot != u32::MAX {
                    return Err((t, *slot as usize, i));
                }
                *slot = i as u32;
            }
            Ok(TagMap::Dense { min, index })
        } else {
            let mut map = HashMap::with_capacity(tags.len());
            for (i, &t) in tags.iter().enumerate() {
                if let Some(first) = map.insert(t, i as u32) {
                    return Err((t, first as usize, i));
                }
            }
            Ok(TagMap::Sparse(map))
        }
    }

    pub(super) fn get(&self, tag: u64) -> Option<usize> {
        match self {
            TagMap::Dense { min, index } => tag
                .checked_sub(*min)
                .and_then(|k| index.get(k as usize))
                .filter(|&&i| i != u32::MAX)
                .map(|&i| i as usize),
            TagMap::Sparse(map) => map.get(&tag).map(|&i| i as usize),
        }
    }
}

/// Sections grouped by (kind, name) in order of first appearance; of each group only the
/// sections of its last time step (several of them when partitions split it).
pub(super) fn group_fields<'d>(
    data: &'d [DataSection],
    notes: &mut Vec<String>,
) -> Vec<Vec<&'d DataSection>> {
    let mut keys: Vec<(DataKind, &str)> = Vec::new();
    for d in data {
        if !keys.contains(&(d.kind, d.name.as_str())) {
            keys.push((d.kind, d.name.as_str()));
        }
    }
    let mut groups = Vec::new();
    for (kind, name) in keys {
        let all: Vec<&DataSection> = data
            .iter()
            .filter(|d| d.kind == kind && d.name == name)
            .collect();
        let last = all.iter().map(|d| d.step).max().unwrap_or(0);
        let mut steps: Vec<i64> = all.iter().map(|d| d.step).collect();
        steps.sort_unstable();
        steps.dedup();
        let chosen: Vec<&DataSection> = all.into_iter().filter(|d| d.step == last).collect();
        if steps.len() > 1 {
            notes.push(format!(
                "{} \"{name}\": {} time steps, using the last (step {last}, time {})",
                kind.section(),
                steps.len(),
                chosen[0].time
            ));
        }
        let mut partitions: Vec<i64> = chosen.iter().map(|d| d.partition).collect();
        partitions.sort_unstable();
        partitions.dedup();
        if partitions.len() > 1 {
            notes.push(format!(
                "{} \"{name}\": {} partitions merged",
                kind.section(),
                partitions.len()
            ));
        }
        groups.push(chosen);
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::super::tests::{one_tet, read_str};

    #[test]
    fn last_time_step_wins_and_partitions_merge() {
        let section = |step: u32, part: u32, entries: &str| {
            let n = entries.lines().count();
            format!(
                "$NodeData\n1\n\"s\"\n1\n{step}.5\n4\n{step}\n1\n{n}\n{part}\n{entries}\n\
                 $EndNodeData\n"
            )
        };
        let m = read_str(&one_tet(&format!(
            "{}{}{}",
            section(0, 0, "10 9\n11 9\n12 9\n13 9"),
            section(1, 1, "10 1\n11 2"),
            section(1, 2, "12 3\n13 4"),
        )))
        .unwrap();
        assert_eq!(m.point_arrays.len(), 1);
        assert_eq!(m.point_arrays[0].values, [1.0, 2.0, 3.0, 4.0]);
        let notes = m.notes.join("; ");
        assert!(
            notes.contains("2 time steps, using the last (step 1, time 1.5)"),
            "{notes}"
        );
        assert!(notes.contains("2 partitions merged"), "{notes}");
    }
}
