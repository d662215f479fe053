//! A strict first pass over URDF text, before urdf-rs reads it, for what urdf-rs lets through or
//! cannot survive: XML nested without bound (its parser recurses, so deep input overflows the stack,
//! which no `catch_unwind` catches), number lists it reads leniently (`xyz="0.025 bogus 0 0.5"`
//! became three numbers), joints in comments, joint types it does not name, revolute and prismatic
//! joints without the `<limit>` the URDF spec requires, and magnitudes no robot has. One linear pass;
//! every error names the element (link or joint name), the attribute and the value.

/// Deepest element nesting accepted (a URDF needs 4 or 5).
pub const MAX_DEPTH: usize = 64;
/// Largest |coordinate| (m) and mass (kg) accepted: beyond them a robot is a typo, and the
/// simulation would blow up on its first step.
pub const MAX_COORDINATE: f64 = 1e4;
pub const MAX_MASS: f64 = 1e6;

/// A problem found, located: the element path (`joint[name=knee].origin`), the value and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanError {
    pub element: String,
    pub value: String,
    pub why: String,
}

/// Attributes holding numbers, by element: (element, attribute, how many numbers, what bounds them).
const NUMERIC: [(&str, &str, usize, Bound); 21] = [
    ("origin", "xyz", 3, Bound::Coordinate),
    ("origin", "rpy", 3, Bound::Finite),
    ("axis", "xyz", 3, Bound::Finite),
    ("box", "size", 3, Bound::Coordinate),
    ("mesh", "scale", 3, Bound::Coordinate),
    ("cylinder", "radius", 1, Bound::Coordinate),
    ("cylinder", "length", 1, Bound::Coordinate),
    ("sphere", "radius", 1, Bound::Coordinate),
    ("capsule", "radius", 1, Bound::Coordinate),
    ("capsule", "length", 1, Bound::Coordinate),
    ("mass", "value", 1, Bound::Mass),
    ("inertia", "ixx", 1, Bound::Mass),
    ("inertia", "ixy", 1, Bound::Mass),
    ("inertia", "ixz", 1, Bound::Mass),
    ("inertia", "iyy", 1, Bound::Mass),
    ("inertia", "iyz", 1, Bound::Mass),
    ("inertia", "izz", 1, Bound::Mass),
    ("limit", "lower", 1, Bound::Finite),
    ("limit", "upper", 1, Bound::Finite),
    ("limit", "effort", 1, Bound::Finite),
    ("dynamics", "damping", 1, Bound::Finite),
];

#[derive(Clone, Copy)]
enum Bound {
    Finite,
    Coordinate,
    Mass,
}

const JOINT_TYPES: [&str; 7] = ["fixed", "revolute", "continuous", "prismatic", "floating", "planar", "spherical"];

/// One start tag: name, attributes, whether it closes itself.
struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, &'a str)>,
    self_closing: bool,
}

/// Checks `text`; the first problem found is returned. On success, the byte ranges of what the
/// simulation never reads and urdf-rs need not see: every `<visual>` and every `<material>` of the
/// robot (exporters write visual-only oddities there, such as a `<texture/>` without a file).
pub fn scan(text: &str) -> Result<Vec<std::ops::Range<usize>>, ScanError> {
    let mut unread: Vec<std::ops::Range<usize>> = Vec::new();
    // Where the open `<visual>` or top-level `<material>` began, with its depth.
    let mut unread_open: Option<(usize, usize)> = None;
    let err = |element: String, value: String, why: &str| ScanError { element, value, why: why.to_string() };
    // The open elements, each with its name and how the path shows it (`link[name=arm]`,
    // `collision[0]`), and per open element the count of `collision`, `visual` and `inertial`
    // children so far.
    let mut open: Vec<(String, Option<String>)> = Vec::new();
    let mut children: Vec<[usize; 3]> = Vec::new();
    // The joint being read: its name, type, and whether it had a <limit>.
    let mut joint: Option<(String, String, bool)> = None;
    let mut rest = text;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt..];
        // A document type with an internal subset can declare entities whose expansion nests
        // elements this pass does not see: URDFs have none, so it is refused.
        if rest.starts_with("<!DOCTYPE") && rest[..rest.find('>').unwrap_or(rest.len())].contains('[') {
            return Err(err("document".into(), "<!DOCTYPE … [".into(), "a document type with entity declarations"));
        }
        // Comments, processing instructions, declarations and CDATA hold no elements.
        let skip = [("<!--", "-->"), ("<?", "?>"), ("<![CDATA[", "]]>"), ("<!", ">")];
        if let Some((_, close)) = skip.iter().find(|(open, _)| rest.starts_with(open)) {
            match rest.find(close) {
                Some(end) => {
                    rest = &rest[end + close.len()..];
                    continue;
                }
                // Broken XML is urdf-rs's to report (it stops where this pass stops).
                None => return Ok(unread),
            }
        }
        let Some(gt) = find_tag_end(rest) else { return Ok(unread) };
        let start = text.len() - rest.len();
        let body = &rest[1..gt];
        rest = &rest[gt + 1..];
        let end = text.len() - rest.len();
        if let Some(name) = body.strip_prefix('/') {
            let name = name.trim();
            if let Some((from, depth)) = unread_open
                && depth == open.len()
            {
                unread.push(from..end);
                unread_open = None;
            }
            if name == "joint"
                && let Some((j, ty, had_limit)) = joint.take()
                && (ty == "revolute" || ty == "prismatic")
                && !had_limit
            {
                return Err(err(
                    format!("joint[name={j}]"),
                    ty,
                    "a revolute or prismatic joint needs a <limit> (lower, upper, effort, velocity)",
                ));
            }
            open.pop();
            children.pop();
            continue;
        }
        let Ok(tag) = parse_tag(body) else { return Ok(unread) };
        let top_material = tag.name == "material" && open.last().is_some_and(|(n, _)| n == "robot");
        if unread_open.is_none() && (tag.name == "visual" || top_material) {
            if tag.self_closing {
                unread.push(start..end);
            } else {
                unread_open = Some((start, open.len() + 1));
            }
        }
        let here = |open: &[(String, Option<String>)]| {
            let p = path(open);
            if p.is_empty() { tag.name.to_string() } else { format!("{p}.{}", tag.name) }
        };
        let attr = |name: &str| tag.attrs.iter().find(|(k, _)| *k == name).map(|(_, v)| *v);
        match tag.name {
            "joint" if open.last().is_some_and(|(n, _)| n == "robot") => {
                let name = attr("name").unwrap_or_default().to_string();
                let ty = attr("type").unwrap_or_default().to_string();
                if !JOINT_TYPES.contains(&ty.as_str()) {
                    let why = "unknown joint type (expected fixed, revolute, continuous, prismatic, floating, planar or spherical)";
                    return Err(err(format!("joint[name={name}].type"), ty, why));
                }
                if tag.self_closing && (ty == "revolute" || ty == "prismatic") {
                    let why = "a revolute or prismatic joint needs a <limit> (lower, upper, effort, velocity)";
                    return Err(err(format!("joint[name={name}]"), ty, why));
                }
                joint = (!tag.self_closing).then_some((name, ty, false));
            }
            "limit" => {
                if let Some(j) = joint.as_mut() {
                    j.2 = true;
                }
            }
            // urdf-rs refuses a second one without naming the link ("duplicate field").
            "inertial" if open.last().is_some_and(|(n, _)| n == "link") => {
                if let Some(c) = children.last_mut() {
                    c[2] += 1;
                    if c[2] > 1 {
                        let why = "a link has at most one <inertial> (merge them into one: total mass, centre of mass, inertia)";
                        return Err(err(here(&open), format!("{} <inertial> elements", c[2]), why));
                    }
                }
            }
            _ => {}
        }
        for (element, attribute, count, bound) in NUMERIC {
            if tag.name != element {
                continue;
            }
            let Some(value) = attr(attribute) else { continue };
            let at = format!("{}.{attribute}", here(&open));
            check_numbers(value, count, bound).map_err(|why| err(at, value.to_string(), &why))?;
        }
        if !tag.self_closing {
            let label = match tag.name {
                "link" | "joint" => attr("name").map(|n| format!("name={n}")),
                "collision" | "visual" => children.last_mut().map(|c| {
                    let k = usize::from(tag.name == "visual");
                    c[k] += 1;
                    (c[k] - 1).to_string()
                }),
                _ => None,
            };
            open.push((tag.name.to_string(), label));
            children.push([0, 0, 0]);
            if open.len() > MAX_DEPTH {
                return Err(err(here(&open[..open.len() - 1]), String::new(), "XML nested deeper than 64 elements"));
            }
        }
    }
    Ok(unread)
}

/// Where the open elements are, as `joint[name=knee].origin` or `link[name=arm].collision[0]`.
fn path(open: &[(String, Option<String>)]) -> String {
    open.iter()
        .skip(1) // <robot>
        .map(|(n, label)| match label {
            Some(v) => format!("{n}[{v}]"),
            None => n.clone(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

/// The `>` that ends the tag starting at `s[0] == '<'`, outside quoted values.
fn find_tag_end(s: &str) -> Option<usize> {
    let mut quote: Option<char> = None;
    for (i, c) in s.char_indices().skip(1) {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '>') => return Some(i),
            _ => {}
        }
    }
    None
}

/// `name attr="v" …` (and a trailing `/`) into a tag.
fn parse_tag(body: &str) -> Result<Tag<'_>, &'static str> {
    let (body, self_closing) = match body.trim_end().strip_suffix('/') {
        Some(b) => (b, true),
        None => (body, false),
    };
    let body = body.trim();
    let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
    let (name, mut rest) = body.split_at(name_end);
    if name.is_empty() {
        return Err("a tag without a name");
    }
    let mut attrs = Vec::new();
    loop {
        rest = rest.trim_start();
        if rest.is_empty() {
            break;
        }
        let eq = rest.find('=').ok_or("an attribute without a value")?;
        let key = rest[..eq].trim();
        let value = rest[eq + 1..].trim_start();
        let quote =
            value.chars().next().filter(|c| *c == '"' || *c == '\'').ok_or("an attribute value without quotes")?;
        let end = value[1..].find(quote).ok_or("an attribute value without its closing quote")?;
        attrs.push((key, &value[1..1 + end]));
        rest = &value[end + 2..];
    }
    Ok(Tag { name, attrs, self_closing })
}

/// Exactly `count` numbers, each finite and within `bound`.
fn check_numbers(value: &str, count: usize, bound: Bound) -> Result<(), String> {
    let tokens: Vec<&str> = value.split_whitespace().collect();
    if tokens.len() != count {
        return Err(format!("needs {count} number(s), has {}", tokens.len()));
    }
    for t in tokens {
        let v: f64 = t.parse().map_err(|_| format!("`{t}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("`{t}` is not finite"));
        }
        let (limit, what) = match bound {
            Bound::Finite => (f64::INFINITY, ""),
            Bound::Coordinate => (MAX_COORDINATE, "m: larger than any robot (at most 1e4)"),
            Bound::Mass => (MAX_MASS, "kg (or kg m²): larger than any robot (at most 1e6)"),
        };
        if v.abs() > limit {
            return Err(format!("{t} {what}"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(body: &str) -> String {
        format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">{body}</robot>")
    }

    #[test]
    fn what_urdf_rs_lets_through_is_caught_and_named() {
        let link = |xyz: &str| {
            format!("<link name=\"a\"><inertial><origin xyz=\"{xyz}\"/><mass value=\"1\"/></inertial></link>")
        };
        assert!(scan(&robot(&link("0 0 0"))).is_ok());
        let e = scan(&robot(&link("0.025 bogus 0 0.5"))).unwrap_err();
        assert_eq!(e.element, "link[name=a].inertial.origin.xyz");
        assert!(e.why.contains("needs 3"), "{e:?}");
        let e = scan(&robot(&link("0.025 0 }"))).unwrap_err();
        assert!(e.why.contains("`}` is not a number"), "{e:?}");
        let e = scan(&robot(&link("1e308 0 0"))).unwrap_err();
        assert!(e.why.contains("larger than any robot"), "{e:?}");
        // A commented-out joint of an unknown type is no joint.
        let commented = "<link name=\"a\"/><!-- <joint name=\"j\" type=\"weird\"> --><link name=\"b\"/>";
        assert!(scan(&robot(commented)).is_ok());
        // Planar and spherical joints pass (the loader expands them); an unknown type is named.
        let planar = "<link name=\"a\"/><joint name=\"p\" type=\"planar\"><parent link=\"a\"/></joint>";
        assert!(scan(&robot(planar)).is_ok());
        let hinge = "<link name=\"a\"/><joint name=\"p\" type=\"hinge\"><parent link=\"a\"/></joint>";
        let e = scan(&robot(hinge)).unwrap_err();
        assert!(e.element == "joint[name=p].type" && e.why.contains("unknown joint type"), "{e:?}");
        let no_limit = "<joint name=\"k\" type=\"revolute\"><axis xyz=\"0 1 0\"/></joint>";
        let e = scan(&robot(no_limit)).unwrap_err();
        assert!(e.element == "joint[name=k]" && e.why.contains("<limit>"), "{e:?}");
        let e = scan(&robot("<joint name=\"s\" type=\"prismatic\"/>")).unwrap_err();
        assert!(e.element == "joint[name=s]" && e.why.contains("<limit>"), "{e:?}");
        let entities = "<!DOCTYPE robot [<!ENTITY a \"<x>\">]><robot name=\"r\"/>";
        assert!(scan(entities).unwrap_err().why.contains("entity"));
        let with_limit =
            "<joint name=\"k\" type=\"revolute\"><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>";
        assert!(scan(&robot(with_limit)).is_ok());
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let deep = format!("{}{}", "<a>".repeat(12_000), "</a>".repeat(12_000));
        let e = scan(&robot(&deep)).unwrap_err();
        assert!(e.why.contains("nested deeper"), "{e:?}");
    }
}
