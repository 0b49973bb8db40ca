//! The design sweep over the accumulator's volume and precharge.

use super::kit::{AXIS_PX, Line, LineChart, PALETTE, SWEEP_SIZE, TITLE_PX, render};
use super::{SweepPoint, Xy};
use crate::font::FAMILY;
use crate::i18n::labels;
use crate::number::fixed;
use crate::{Error, Lang, Result};

/// The design sweep: peak pressure \[MPa\] (left) and recovered energy \[kJ\] (right) over the
/// accumulator volume V0 \[L\], one line per precharge P0 \[MPa\].
pub fn design_sweep(points: &[SweepPoint], lang: Lang) -> Result<Vec<u8>> {
    let what = "design sweep";
    let tx = &labels(lang).figures;
    if let Some(p) = points.iter().find(|p| {
        ![p.v0_l, p.p0_mpa, p.peak_mpa, p.recovered_j]
            .iter()
            .all(|v| v.is_finite())
    }) {
        return Err(Error::Input {
            what,
            detail: format!("non-finite sweep point {p:?}"),
        });
    }
    let mut p0s: Vec<f64> = points.iter().map(|p| p.p0_mpa).collect();
    p0s.sort_by(f64::total_cmp);
    p0s.dedup();
    let mut by_p0: Vec<(f64, Vec<SweepPoint>)> = p0s
        .iter()
        .map(|p0| {
            (
                *p0,
                points.iter().filter(|p| p.p0_mpa == *p0).copied().collect(),
            )
        })
        .collect();
    for (_, pts) in &mut by_p0 {
        pts.sort_by(|a, b| a.v0_l.total_cmp(&b.v0_l));
    }
    let v0: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.v0_l).collect())
        .collect();
    let peak: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.peak_mpa).collect())
        .collect();
    let kj: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.recovered_j / 1e3).collect())
        .collect();
    let labels: Vec<String> = by_p0
        .iter()
        .map(|(p0, _)| format!("P0 = {} {}", fixed(lang, *p0, 1), labels(lang).mpa))
        .collect();
    let left = sweep_panel(
        tx.sweep_peak_title,
        tx.v0_l,
        tx.peak_mpa,
        &v0,
        &peak,
        &labels,
    );
    let right = sweep_panel(
        tx.sweep_energy_title,
        tx.v0_l,
        tx.recovered_kj,
        &v0,
        &kj,
        &labels,
    );
    left.ranges()?;
    right.ranges()?;
    render(what, SWEEP_SIZE, |root| {
        let root = root
            .margin(12, 0, 0, 0)
            .titled(tx.sweep_title, (FAMILY, TITLE_PX))?;
        let panels = root.split_evenly((1, 2));
        left.draw(&panels[0], lang)?;
        right.draw(&panels[1], lang)?;
        Ok(())
    })
}

fn sweep_panel<'a>(
    title: &'static str,
    x_desc: &'static str,
    y_desc: &'static str,
    xs: &'a [Vec<f64>],
    ys: &'a [Vec<f64>],
    labels: &[String],
) -> LineChart<'a> {
    LineChart {
        what: "design sweep",
        title: title.to_owned(),
        x_desc,
        y_desc: y_desc.to_owned(),
        lines: xs
            .iter()
            .zip(ys)
            .zip(labels)
            .enumerate()
            .map(|(i, ((x, y), label))| Line {
                xy: Xy::new(x, y),
                label: label.clone(),
                color: PALETTE[i % PALETTE.len()],
                width: 2,
            })
            .collect(),
        markers: true,
        title_px: AXIS_PX + 2,
        ..LineChart::default()
    }
}
