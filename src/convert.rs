//! Batch conversion (`penplot convert`): which output each input goes to, and one file's
//! conversion. The command line runs the plan, in parallel, and prints.
//!
//! The rules a user relies on live here, once: several inputs need an output directory; inputs with
//! the same name get distinct outputs; no output is ever one of the inputs; every warning names its
//! file.

use crate::error::{Error, Result};
use crate::job::{self, Options};
use crate::output::Format;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// What a conversion will do: the format, and for each input the file it is written to.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The output format.
    pub format: Format,
    /// The directory the outputs go to, in directory mode.
    pub dir: Option<String>,
    /// `(input, output)` pairs, in the order given.
    pub jobs: Vec<(String, String)>,
}

/// Plans a conversion of `inputs` to `output` (a file, or a directory: ending in `/` or existing).
/// `format` (`--format`) picks the format in directory mode; otherwise the output's extension does.
///
/// ```
/// use penplot::convert::plan;
/// let opts = penplot::job::Options::default();
/// let p = plan(&["a/x.svg".into(), "b/x.svg".into()], "out/", None, &opts)?;
/// assert_eq!(p.jobs[0].1, "out/a_x.hpgl");
/// assert_eq!(p.jobs[1].1, "out/b_x.hpgl");
/// // Several inputs and one output file is a usage error.
/// assert!(plan(&["a.svg".into(), "b.svg".into()], "out.hpgl", None, &opts).is_err());
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn plan(inputs: &[String], output: &str, format: Option<&str>, opts: &Options) -> Result<Plan> {
    let dir_mode = output.ends_with('/') || Path::new(output).is_dir();
    if inputs.len() > 1 && !dir_mode && output != "-" {
        return Err(Error::usage(format!(
            "{} inputs and one output file `{output}`: give a directory (-o {output}/) for several inputs",
            inputs.len()
        )));
    }
    if inputs.len() > 1 && output == "-" {
        return Err(Error::usage("several inputs cannot all go to standard output: give -o DIR/"));
    }
    let format = match format {
        Some("svg") => Format::Svg,
        Some("png") => Format::Png,
        Some("hpgl") | Some("plt") => Format::Hpgl,
        Some("gcode") => Format::Gcode,
        Some(other) => return Err(Error::usage(format!("--format {other}: use svg, png, hpgl or gcode"))),
        None if dir_mode => match job::device(opts)?.map(|p| p.language) {
            Some(crate::profile::Language::Gcode) => Format::Gcode,
            _ => Format::Hpgl,
        },
        None => Format::from_path(output)?,
    };
    let ext = match format {
        Format::Svg => "svg",
        Format::Png => "png",
        Format::Hpgl => "hpgl",
        Format::Gcode => "gcode",
    };
    let jobs: Vec<(String, String)> = if dir_mode {
        let stem = |p: &str| Path::new(p).file_stem().and_then(|s| s.to_str()).unwrap_or("out").to_string();
        let mut count: HashMap<String, usize> = HashMap::new();
        for i in inputs {
            *count.entry(stem(i)).or_insert(0) += 1;
        }
        let mut taken = HashSet::new();
        inputs
            .iter()
            .map(|i| {
                // Inputs with the same stem (from different folders) get their folder's name in
                // front, then a number, so no output overwrites another.
                let s = stem(i);
                let parent =
                    Path::new(i).parent().and_then(|p| p.file_name()).and_then(|p| p.to_str()).unwrap_or("");
                let mut name = if count[&s] > 1 && !parent.is_empty() { format!("{parent}_{s}") } else { s };
                let base = name.clone();
                let mut k = 2;
                while !taken.insert(name.clone()) {
                    name = format!("{base}-{k}");
                    k += 1;
                }
                (i.clone(), Path::new(output).join(format!("{name}.{ext}")).display().to_string())
            })
            .collect()
    } else {
        vec![(inputs[0].clone(), output.to_string())]
    };
    // No output may be an input: converting `a.svg -o a.svg` would destroy the drawing.
    let canon = |p: &str| -> Option<PathBuf> { Path::new(p).canonicalize().ok() };
    let inputs_canon: HashSet<PathBuf> = inputs.iter().filter_map(|i| canon(i)).collect();
    for (input, out) in &jobs {
        if out == "-" {
            continue;
        }
        let same = canon(out).is_some_and(|o| inputs_canon.contains(&o)) || out == input;
        if same {
            return Err(Error::usage(format!(
                "{out}: this output is one of the inputs; choose another output name"
            )));
        }
    }
    Ok(Plan { format, dir: dir_mode.then(|| output.to_string()), jobs })
}

/// Converts one input into `out` in `format`; returns the warnings, each naming the input.
pub fn convert_one(input: &str, out: &str, format: Format, opts: &Options) -> Result<Vec<String>> {
    let mut opts = opts.clone();
    opts.resolve_device_for(format);
    let (drawing, mut warnings) = job::load(input, &opts)?;
    // What the drawing cannot be written as (too big for the paper, more pens than the device)
    // is said of the input, so a batch's messages each name their file.
    let (bytes, w) = job::emit_format(&drawing, format, &opts, false, 150.0).map_err(|e| {
        if e.kind == crate::error::ErrorKind::Input && !e.message.contains(input) {
            e.context(input)
        } else {
            e
        }
    })?;
    warnings.extend(w);
    crate::output::write_atomic(out, &bytes)?;
    Ok(job::name_warnings(input, warnings))
}
