//! The page ↔ plotter mapping of every paper, the rounding carry of relative HP-GL, and HP-GL
//! written then read back.

use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::input::parse_hpgl;
use penplot::output::{write_hpgl, PlotterMap};
use penplot::profile::Profile;

fn area(profile: &Profile, paper: &penplot::profile::Paper) -> PageSize {
    PageSize::new(
        (paper.x_range[1] - paper.x_range[0]) as f64 * profile.unit_mm,
        (paper.y_range[1] - paper.y_range[0]) as f64 * profile.unit_mm,
    )
}

#[test]
fn page_corners_land_on_hard_clip_corners_for_every_paper() {
    let p = Profile::find("hp7475a").unwrap();
    assert_eq!(p.papers.len(), 4);
    for paper in &p.papers {
        let page = area(&p, paper);
        let m = PlotterMap::new(&p, paper, page);
        let (x, y) = (paper.x_range, paper.y_range);
        let cases = [
            (Point::new(0.0, 0.0), (x[0], y[1])), // top-left of the page: plotter y is up
            (Point::new(page.width, 0.0), (x[1], y[1])),
            (Point::new(0.0, page.height), (x[0], y[0])),
            (Point::new(page.width, page.height), (x[1], y[0])),
        ];
        for (page_pt, (dx, dy)) in cases {
            let d = m.to_device(page_pt);
            assert!(
                (d.x - dx as f64).abs() < 1e-9 && (d.y - dy as f64).abs() < 1e-9,
                "{}: {page_pt:?} → {d:?}",
                paper.name
            );
            assert!((m.to_page(d) - page_pt).length() < 1e-9);
        }
        // The same area as a portrait page is turned a quarter turn: its corners land on the corners too.
        let portrait = PageSize::new(page.height, page.width);
        let r = PlotterMap::new(&p, paper, portrait);
        assert!(r.is_rotated());
        for c in [
            Point::ZERO,
            Point::new(portrait.width, 0.0),
            Point::new(0.0, portrait.height),
            Point::new(portrait.width, portrait.height),
        ] {
            let d = r.to_device(c);
            assert!([x[0], x[1]].iter().any(|v| (d.x - *v as f64).abs() < 1e-9), "{}: {d:?}", paper.name);
            assert!([y[0], y[1]].iter().any(|v| (d.y - *v as f64).abs() < 1e-9), "{}: {d:?}", paper.name);
            assert!((r.to_page(d) - c).length() < 1e-9);
        }
        // Not mirrored: page right turns to plotter up, page down to plotter right.
        let o = r.to_device(Point::ZERO);
        assert!(r.to_device(Point::new(1.0, 0.0)).y > o.y && r.to_device(Point::new(0.0, 1.0)).x > o.x);
        // A real A4/A3 page is centred on the area.
        let sheet = PageSize::new(paper.size_mm[0], paper.size_mm[1]);
        let c =
            PlotterMap::new(&p, paper, sheet).to_device(Point::new(sheet.width / 2.0, sheet.height / 2.0));
        assert!(
            (c.x - (x[0] + x[1]) as f64 / 2.0).abs() < 1e-6
                && (c.y - (y[0] + y[1]) as f64 / 2.0).abs() < 1e-6
        );
    }
}

#[test]
fn relative_rounding_is_carried_over_a_10000_step_spiral() {
    let p = Profile::find("hp7475a").unwrap();
    let paper = p.paper(Some("a4")).unwrap();
    let page = area(&p, paper);
    let m = PlotterMap::new(&p, paper, page);
    // 10,000 steps of about a third of a plotter unit each way: truncating or rounding each step
    // independently would drift by thousands of units.
    let c = Point::new(page.width / 2.0, page.height / 2.0);
    let pts: Vec<Point> = (0..=10_000)
        .map(|i| {
            let a = i as f64 * 0.01;
            c + Point::new(a.cos(), a.sin()) * (5.0 + i as f64 * 0.008)
        })
        .collect();
    let end = *pts.last().unwrap();
    let mut d = Drawing::new(page);
    d.add(1, Polyline::new(pts.clone()));
    let (hpgl, report) = write_hpgl(&d, &p, &m);
    assert_eq!(report.clipped_segments, 0);
    assert!(hpgl.contains("PR;"));
    let plot = parse_hpgl(hpgl.as_bytes());
    assert_eq!(plot.strokes.len(), 1);
    let got = *plot.strokes[0].1.last().unwrap();
    let want = m.to_device(end);
    assert!((got - want).abs().max_element() <= 0.5 + 1e-9, "{got:?} vs {want:?}");
    // Every vertex, not only the last, is within half a unit.
    let read: Vec<Point> = plot.strokes[0].1.clone();
    let mut k = 0;
    for q in &pts {
        let w = m.to_device(*q);
        let r = (w.x.round(), w.y.round());
        if k < read.len() && (read[k].x, read[k].y) == r {
            k += 1;
        }
        assert!((w - Point::new(r.0, r.1)).abs().max_element() <= 0.5);
    }
    assert_eq!(k, read.len(), "the read-back vertices are the rounded true vertices, in order");
}

#[test]
fn hpgl_round_trip_within_one_unit() {
    let p = Profile::find("hp7475a").unwrap();
    for paper in &p.papers {
        let page = PageSize::new(paper.size_mm[0], paper.size_mm[1]);
        let m = PlotterMap::new(&p, paper, page);
        let mut d = Drawing::new(page);
        let mut s = 3u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let clip = m.clip_rect();
        for pen in 1..=3 {
            for _ in 0..50 {
                let pts = (0..5)
                    .map(|_| Point::new(clip.min.x + r() * clip.width(), clip.min.y + r() * clip.height()))
                    .collect();
                d.add(pen, Polyline::new(pts));
            }
        }
        let (hpgl, _) = write_hpgl(&d, &p, &m);
        let back = parse_hpgl(hpgl.as_bytes()).to_drawing(Some((&m, page)), p.unit_mm);
        assert_eq!(back.path_count(), d.path_count());
        for (a, b) in d.paths().zip(back.paths()) {
            assert_eq!(a.points.len(), b.points.len());
            for (x, y) in a.points.iter().zip(&b.points) {
                assert!((*x - *y).abs().max_element() <= p.unit_mm * 0.5 + 1e-9);
            }
        }
    }
}
