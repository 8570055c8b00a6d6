//! Corrections to the SVG text before usvg 0.45 reads it, where usvg draws otherwise than browsers
//! (and resvg's own reference renderings) do.

/// A nested `<svg>` with a `transform` attribute (SVG 2): usvg 0.45 applies the transform twice,
/// once on the group it makes for the element and once more on the viewport group inside it, so
/// the content lands twice as far as a browser puts it. Moving the transform onto a `<g>` around
/// the element gives the browser's result (a `<g>`'s transform is applied once, and the nested
/// viewport's position, size and clip are its own, unchanged). Returns the corrected text, or `None`
/// when there is nothing to correct.
pub(super) fn nested_svg_transforms(text: &str) -> Option<String> {
    if text.matches("svg").count() < 3 || !text.contains("transform") {
        return None;
    }
    let doc = roxmltree::Document::parse_with_options(
        text,
        roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() },
    )
    .ok()?;
    // (position, removed bytes, inserted text), applied from the end.
    let mut edits: Vec<(usize, usize, String)> = Vec::new();
    for node in doc.root_element().descendants().skip(1) {
        if !(node.is_element() && node.tag_name().name() == "svg") {
            continue;
        }
        let Some(attr) = node.attributes().find(|a| a.name() == "transform" && a.namespace().is_none())
        else {
            continue;
        };
        let (el, at, val) = (node.range(), attr.range(), attr.range_value());
        // Only elements written in the text itself (not expanded from an entity).
        let written = text.get(el.clone()).is_some_and(|s| s.starts_with('<'))
            && text.get(at.clone()).is_some_and(|s| s.starts_with("transform"))
            && at.start > el.start
            && at.end <= el.end
            && val.start > at.start
            && val.end < at.end;
        if !written {
            continue;
        }
        let quote = &text[val.start - 1..val.start];
        let value = &text[val.clone()];
        edits.push((el.start, 0, format!("<g transform={quote}{value}{quote}>")));
        edits.push((at.start, at.end - at.start, String::new()));
        edits.push((el.end, 0, "</g>".to_string()));
    }
    if edits.is_empty() {
        return None;
    }
    // Later positions first. Two insertions meet only between sibling elements (`</svg><svg`): the
    // start tag goes in first, so the end tag lands before it.
    let rank = |e: &(usize, usize, String)| usize::from(e.2.starts_with("</"));
    edits.sort_by(|a, b| b.0.cmp(&a.0).then(rank(a).cmp(&rank(b))));
    let mut out = text.to_string();
    for (pos, len, ins) in edits {
        out.replace_range(pos..pos + len, &ins);
    }
    Some(out)
}

/// The `clipPath` elements with nothing in them that something refers to (`url(#id)`): what they
/// clip is not drawn (usvg drops it, as browsers do), which deserves a word to the user.
pub(super) fn empty_clip_paths(text: &str) -> usize {
    if !text.contains("clipPath") {
        return 0;
    }
    let Ok(doc) = roxmltree::Document::parse_with_options(
        text,
        roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() },
    ) else {
        return 0;
    };
    doc.descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "clipPath")
        .filter(|n| !n.children().any(|c| c.is_element()))
        .filter(|n| n.attribute("id").is_some_and(|id| text.contains(&format!("#{id})"))))
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_empty_clip_paths_in_use() {
        let t = r#"<svg><clipPath id="a"/><clipPath id="b"><rect/></clipPath><clipPath id="c"></clipPath><g clip-path="url(#a)"/></svg>"#;
        assert_eq!(empty_clip_paths(t), 1);
    }

    #[test]
    fn moves_the_transform_of_nested_svg_onto_a_group() {
        let t = r#"<svg xmlns="http://www.w3.org/2000/svg"><svg width="10" transform='translate(5 5)'><rect/></svg></svg>"#;
        let fixed = nested_svg_transforms(t).unwrap();
        assert_eq!(
            fixed,
            r#"<svg xmlns="http://www.w3.org/2000/svg"><g transform='translate(5 5)'><svg width="10" ><rect/></svg></g></svg>"#
        );
        assert!(nested_svg_transforms(r#"<svg transform="scale(2)"><rect/></svg>"#).is_none());
        let two = r#"<svg><svg transform="scale(2)"/><svg transform="scale(3)"/></svg>"#;
        assert_eq!(
            nested_svg_transforms(two).unwrap(),
            r#"<svg><g transform="scale(2)"><svg /></g><g transform="scale(3)"><svg /></g></svg>"#
        );
    }
}
