//! `synth poles`: the open-loop pole map of the LILA3D family (Figure 3-6).

use analysis::plot::{pole_map, Format, PoleSeries};
use anyhow::Result;
use models::Kind;
use num_complex::Complex64;
use serde::Serialize;

use crate::args::{Cli, PolesArgs};
use crate::commands::vehicle_and_trajectory;
use crate::output::{announce, Staging};

#[derive(Serialize)]
struct PolesJson {
    kind: Kind,
    models: Vec<ModelPoles>,
}

#[derive(Serialize)]
struct ModelPoles {
    t_s: f64,
    p0_deg_s: f64,
    /// [re, im] pairs, rad/s
    poles: Vec<[f64; 2]>,
}

pub fn run(cli: &Cli, args: &PolesArgs) -> Result<()> {
    let kind = crate::commands::model_kind(args.flex, args.aeroelastic);
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    let grid = crate::commands::build_grid(&vehicle, &tr, &args.t_s, &args.p0_deg_s, kind)?;
    let mut json = PolesJson { kind, models: Vec::new() };
    let mut by_p0: Vec<Vec<Complex64>> = vec![Vec::new(); args.p0_deg_s.len()];
    for (it, &t) in args.t_s.iter().enumerate() {
        for (ip, &p0) in args.p0_deg_s.iter().enumerate() {
            let poles = grid.get(it, ip).ss.poles()?;
            by_p0[ip].extend(poles.iter().copied());
            json.models.push(ModelPoles { t_s: t, p0_deg_s: p0, poles: poles.iter().map(|z| [z.re, z.im]).collect() });
        }
    }
    let series: Vec<PoleSeries> = args
        .p0_deg_s
        .iter()
        .zip(by_p0)
        .map(|(p0, poles)| PoleSeries { label: format!("P0 = {p0} deg/s"), poles })
        .collect();
    let times = match args.t_s.as_slice() {
        [a, .., b] if args.t_s.len() > 4 => format!("{a} to {b} s ({} times)", args.t_s.len()),
        t => t.iter().map(|t| format!("{t}")).collect::<Vec<_>>().join(", ") + " s",
    };
    let title = format!("LILA3D {} poles, T = {times}", kind.name());
    let mut stage = Staging::new(&args.out)?;
    stage.write_json("poles.json", &json)?;
    // the whole map, then a zoom on the rigid poles, where the roll rate acts
    let rigid: Vec<&Complex64> = series.iter().flat_map(|s| &s.poles).filter(|z| z.norm() < 5.0).collect();
    let re = rigid.iter().map(|z| z.re.abs()).fold(0.1, f64::max) * 1.15;
    let im = rigid.iter().map(|z| z.im.abs()).fold(0.1, f64::max) * 1.15;
    let zoom = Some(((-re, re), (-im, im)));
    let zoom_title = format!("{title}, rigid zoom");
    for (name, f, window, t) in [
        ("poles.png", Format::Png, None, &title),
        ("poles.svg", Format::Svg, None, &title),
        ("poles_rigid.png", Format::Png, zoom, &zoom_title),
        ("poles_rigid.svg", Format::Svg, zoom, &zoom_title),
    ] {
        let p = stage.path(name);
        pole_map(&p, f, t, &series, window)?;
    }
    announce(&stage.commit()?);
    Ok(())
}
