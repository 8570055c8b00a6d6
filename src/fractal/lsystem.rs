//! L-systems drawn with a turtle: `F`/`G` draw a step, `f`/`g` move without drawing, `+`/`-` turn left
//! and right by the angle, `[`/`]` push and pop the turtle, `|` turns around; other letters are
//! variables that only rewrite. Rules may be stochastic (several weighted successors, seeded).

use crate::geom::{Point, Polyline};
use crate::rng::Rng;
use std::collections::HashMap;

/// One L-system.
#[derive(Clone, Debug, PartialEq)]
pub struct LSystem {
    /// The starting word.
    pub axiom: String,
    /// Successors per symbol: `(weight, word)`; one entry is a deterministic rule.
    pub rules: HashMap<char, Vec<(f64, String)>>,
    /// Turning angle in degrees.
    pub angle: f64,
    /// Number of rewriting steps.
    pub depth: u32,
    /// Seed for stochastic rules.
    pub seed: u64,
}

/// Whether `c` is a symbol the turtle or the rewriting understands.
pub fn is_symbol(c: char) -> bool {
    c.is_ascii_alphabetic() || matches!(c, '+' | '-' | '[' | ']' | '|')
}

/// Checks a word, naming the first unknown symbol.
pub fn check_word(word: &str) -> Result<(), String> {
    match word.chars().find(|c| !is_symbol(*c)) {
        None => Ok(()),
        Some(c) => Err(format!(
            "unknown symbol `{c}`: use letters (F, G draw; f, g move; others rewrite only), + - [ ] |"
        )),
    }
}

fn draws(c: char) -> bool {
    c == 'F' || c == 'G'
}

fn moves(c: char) -> bool {
    draws(c) || c == 'f' || c == 'g'
}

impl LSystem {
    /// The largest number of drawn steps the system can produce (over every stochastic choice),
    /// counted without expanding: `steps(c, d) = Σ steps(s, d − 1)` over the longest successor of `c`.
    pub fn max_steps(&self) -> u128 {
        self.max_weight(0, |c| u128::from(moves(c)))
    }

    /// The largest number of symbols the turtle visits (every symbol of every level of the
    /// expansion, drawing or not), counted without expanding: the work of [`LSystem::strokes`]. A
    /// system whose symbols never draw still costs this much, so the budget counts it.
    pub fn max_symbols(&self) -> u128 {
        self.max_weight(1, |_| 1)
    }

    /// The largest total weight of the expansion over every stochastic choice, memoised by symbol
    /// and depth: a symbol that is expanded weighs `interior` plus the weights of its heaviest
    /// successor's symbols one level down; a symbol left as it is weighs `leaf(c)`.
    fn max_weight(&self, interior: u128, leaf: fn(char) -> u128) -> u128 {
        fn go(
            sys: &LSystem,
            c: char,
            d: u32,
            w: (u128, fn(char) -> u128),
            memo: &mut HashMap<(char, u32), u128>,
        ) -> u128 {
            if let Some(&v) = memo.get(&(c, d)) {
                return v;
            }
            let v = match sys.rules.get(&c) {
                Some(succ) if d > 0 => succ
                    .iter()
                    .map(|(_, word)| {
                        word.chars().map(|s| go(sys, s, d - 1, w, memo)).fold(w.0, |a, b| a.saturating_add(b))
                    })
                    .max()
                    .unwrap_or(w.0),
                _ => (w.1)(c),
            };
            memo.insert((c, d), v);
            v
        }
        let mut memo = HashMap::new();
        self.axiom
            .chars()
            .map(|c| go(self, c, self.depth, (interior, leaf), &mut memo))
            .fold(0u128, |a, b| a.saturating_add(b))
    }

    /// Runs the turtle over the expanded word without building it (a stack of successor cursors, so
    /// memory stays proportional to the depth), starting at the origin heading along +x with unit
    /// steps. `+` turns left as seen on the page (y down). Returns the strokes in drawing order.
    pub fn strokes(&self) -> Vec<Polyline> {
        let mut rng = Rng(self.seed);
        let turn = self.angle.to_radians();
        // Exact headings when the angle divides the full turn.
        let k = 360.0 / self.angle;
        let table: Option<Vec<Point>> =
            (k.fract().abs() < 1e-12 && k.abs() <= 3600.0 && k != 0.0).then(|| {
                let n = k.abs() as usize;
                (0..n)
                    .map(|i| {
                        let a = -(i as f64) * std::f64::consts::TAU / n as f64;
                        // Snap 0, ±½ and ±1 so lattice positions stay exact.
                        let snap = |v: f64| {
                            if (v * 2.0 - (v * 2.0).round()).abs() < 1e-12 {
                                (v * 2.0).round() / 2.0
                            } else {
                                v
                            }
                        };
                        Point::new(snap(a.cos()), snap(a.sin()))
                    })
                    .collect()
            });
        let n_dirs = table.as_ref().map(|t| t.len() as i64).unwrap_or(0);
        let sign = if self.angle < 0.0 { -1 } else { 1 };
        let mut pos = Point::ZERO;
        let mut heading_i: i64 = 0;
        let mut heading = 0.0f64;
        let mut stack: Vec<(Point, i64, f64)> = Vec::new();
        let mut strokes: Vec<Polyline> = Vec::new();
        let mut current = Polyline::new(vec![pos]);
        let dir = |hi: i64, h: f64| -> Point {
            match &table {
                Some(t) => t[hi.rem_euclid(n_dirs) as usize],
                None => Point::new(h.cos(), -h.sin()),
            }
        };
        // Successors as character slices, and a stack of cursors (word, index, remaining depth).
        let succ: HashMap<char, Vec<(f64, Vec<char>)>> = self
            .rules
            .iter()
            .map(|(k, v)| (*k, v.iter().map(|(w, s)| (*w, s.chars().collect())).collect()))
            .collect();
        let axiom: Vec<char> = self.axiom.chars().collect();
        let mut cursors: Vec<(&[char], usize, u32)> = vec![(&axiom, 0, self.depth)];
        while let Some(top) = cursors.last_mut() {
            let (word, i, d) = (top.0, top.1, top.2);
            if i >= word.len() {
                cursors.pop();
                continue;
            }
            top.1 += 1;
            let c = word[i];
            if d > 0 {
                if let Some(alts) = succ.get(&c) {
                    let pick: &[char] = if alts.len() == 1 {
                        &alts[0].1
                    } else {
                        let total: f64 = alts.iter().map(|s| s.0).sum();
                        let mut r = rng.next_f64() * total;
                        let mut pick: &[char] = &alts[alts.len() - 1].1;
                        for (wt, s) in alts {
                            if r < *wt {
                                pick = s;
                                break;
                            }
                            r -= wt;
                        }
                        pick
                    };
                    cursors.push((pick, 0, d - 1));
                    continue;
                }
            }
            match c {
                _ if draws(c) => {
                    pos += dir(heading_i, heading);
                    current.points.push(pos);
                }
                'f' | 'g' => {
                    pos += dir(heading_i, heading);
                    if current.points.len() >= 2 {
                        strokes.push(std::mem::take(&mut current));
                    }
                    current = Polyline::new(vec![pos]);
                }
                '+' => {
                    heading_i += sign;
                    heading += turn;
                }
                '-' => {
                    heading_i -= sign;
                    heading -= turn;
                }
                '|' => {
                    heading_i += n_dirs / 2;
                    heading += std::f64::consts::PI;
                }
                '[' => stack.push((pos, heading_i, heading)),
                ']' => {
                    if let Some((p, hi, h)) = stack.pop() {
                        if p != pos {
                            if current.points.len() >= 2 {
                                strokes.push(std::mem::take(&mut current));
                            }
                            current = Polyline::new(vec![p]);
                        }
                        pos = p;
                        heading_i = hi;
                        heading = h;
                    }
                }
                _ => {}
            }
        }
        if current.points.len() >= 2 {
            strokes.push(current);
        }
        strokes
    }
}
