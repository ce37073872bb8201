//! What an MJCF text declares, counted without MuJoCo: the loaded model is checked against
//! it, so that a struct field read at the wrong offset is an error rather than garbage.

/// Counts of the `<worldbody>` tree and `<actuator>` section of an MJCF document.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MjcfCounts {
    /// Bodies including the world body.
    pub nbody: usize,
    pub njnt: usize,
    pub nq: usize,
    pub nv: usize,
    pub ngeom: usize,
    pub nu: usize,
    /// `<option timestep>`, if given.
    pub timestep: Option<f64>,
    /// `(body index, mass)` of each body with an `<inertial mass=..>` (bodies numbered as
    /// MuJoCo does: depth first in document order, the world body 0).
    pub masses: Vec<(usize, f64)>,
}

/// Counts what `xml` declares. Only tags are read (comments, declarations and text are
/// skipped); `<default>` classes that change a joint's type are not followed, so a model
/// relying on them fails the check rather than passing it wrongly.
pub fn count(xml: &str) -> MjcfCounts {
    let mut counts = MjcfCounts {
        nbody: 1,
        ..MjcfCounts::default()
    };
    let mut stack: Vec<String> = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        if let Some(after) = rest.strip_prefix("<!--") {
            rest = after.find("-->").map_or("", |end| &after[end + 3..]);
            continue;
        }
        let Some(end) = tag_end(rest) else { break };
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            if let Some(pos) = stack.iter().rposition(|open| open == name.trim()) {
                stack.truncate(pos);
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name_end = tag.find(char::is_whitespace).unwrap_or(tag.len());
        let (name, attributes) = tag.split_at(name_end);
        let in_world = stack.iter().any(|open| open == "worldbody");
        let parent = stack.last().map(String::as_str);
        match name {
            "body" if in_world => {
                counts.nbody += 1;
            }
            "inertial" if in_world && parent == Some("body") => {
                if let Some(mass) = attribute(attributes, "mass").and_then(|m| m.parse().ok()) {
                    counts.masses.push((counts.nbody - 1, mass));
                }
            }
            "freejoint" if in_world => add_joint(&mut counts, "free"),
            "joint" if in_world => add_joint(
                &mut counts,
                attribute(attributes, "type").unwrap_or("hinge"),
            ),
            "geom" if in_world => counts.ngeom += 1,
            "option" => {
                counts.timestep = attribute(attributes, "timestep").and_then(|t| t.parse().ok())
            }
            _ if parent == Some("actuator") => counts.nu += 1,
            _ => {}
        }
        if !self_closing {
            stack.push(name.to_string());
        }
    }
    counts
}

fn add_joint(counts: &mut MjcfCounts, kind: &str) {
    let (nq, nv) = match kind {
        "free" => (7, 6),
        "ball" => (4, 3),
        _ => (1, 1),
    };
    counts.njnt += 1;
    counts.nq += nq;
    counts.nv += nv;
}

/// The index of the `>` closing the tag at the start of `text` (quotes respected).
fn tag_end(text: &str) -> Option<usize> {
    let mut quote = None;
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '>') => return Some(i),
            _ => {}
        }
    }
    None
}

/// The value of `name="..."` among a tag's attributes.
fn attribute<'a>(attributes: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = attributes;
    while let Some(eq) = rest.find('=') {
        let key = rest[..eq].trim();
        let value = rest[eq + 1..].trim_start();
        let quote = value.chars().next()?;
        let value = &value[quote.len_utf8()..];
        let close = value.find(quote)?;
        if key == name {
            return Some(&value[..close]);
        }
        rest = &value[close + 1..];
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_a_floating_chain() {
        let xml = r#"<mujoco><option timestep="0.0005"/>
            <default><joint type="slide"/></default>
            <worldbody><!-- <body> in a comment -->
              <geom type="plane" size="1 1 0.1"/>
              <body name="a"><freejoint/><inertial pos="0 0 0" mass="2.5" diaginertia="1 1 1"/>
                <geom type="sphere" size="0.1"/>
                <body name="b"><joint name="j" axis="0 1 0"/><joint type="ball"/>
                  <inertial pos="0 0 0" mass='0.5' diaginertia="1 1 1"/></body>
              </body>
            </worldbody>
            <actuator><motor joint="j"/></actuator>
            <equality><joint joint1="j"/></equality></mujoco>"#;
        let c = count(xml);
        assert_eq!(
            (c.nbody, c.njnt, c.nq, c.nv, c.ngeom, c.nu),
            (3, 3, 12, 10, 2, 1)
        );
        assert_eq!(c.timestep, Some(0.0005));
        assert_eq!(c.masses, vec![(1, 2.5), (2, 0.5)]);
    }
}
