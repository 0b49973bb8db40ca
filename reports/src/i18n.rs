//! Every label of the figures and the report, in English and Russian.

use crate::Lang;

/// Labels of one language.
pub(crate) struct Text {
    pub time_s: &'static str,
    pub phi_rad: &'static str,
    pub sin_beta: &'static str,
    pub fig3_title: &'static str,
    pub fig4_title: &'static str,
    pub fig5_title: &'static str,
    pub pressure_mpa: &'static str,
    pub without_acc: &'static str,
    pub with_acc: &'static str,
    pub acc_pressure: &'static str,
    pub run_title: &'static str,
    pub piston: &'static str,
    pub accumulator: &'static str,
    pub peaks: &'static str,
    pub lift: &'static str,
    pub lower: &'static str,
    pub hold: &'static str,
    pub box_title: &'static str,
    pub peak_mpa: &'static str,
    pub mean: &'static str,
    pub cycle_peaks: &'static str,
    pub energy_title: &'static str,
    pub cycle: &'static str,
    pub energy_kj: &'static str,
    pub lift_energy: &'static str,
    pub stored_energy: &'static str,
    pub returned_energy: &'static str,
    pub mve_title: &'static str,
    pub model: &'static str,
    pub experiment: &'static str,
    pub scatter_title: &'static str,
    pub experiment_mpa: &'static str,
    pub model_mpa: &'static str,
    pub regression: &'static str,
    pub identity: &'static str,
    pub sweep_title: &'static str,
    pub sweep_peak_title: &'static str,
    pub sweep_energy_title: &'static str,
    pub v0_l: &'static str,
    pub recovered_kj: &'static str,
    pub mpa: &'static str,
}

static EN: Text = Text {
    time_s: "Time t, s",
    phi_rad: "Boom angle φ, rad",
    sin_beta: "sin β",
    fig3_title: "sin β versus boom angle φ (paper, Fig. 3)",
    fig4_title: "Boom angle φ over time (paper, Fig. 4)",
    fig5_title: "Piston-side line pressure p(t) (paper, Fig. 5)",
    pressure_mpa: "Pressure, MPa",
    without_acc: "without accumulator",
    with_acc: "with accumulator",
    acc_pressure: "accumulator pressure P_A",
    run_title: "Run",
    piston: "piston side p",
    accumulator: "accumulator P_A",
    peaks: "cycle peaks",
    lift: "lift",
    lower: "lower",
    hold: "hold",
    box_title: "Peak pressure per cycle (Table 1 as a picture)",
    peak_mpa: "Peak pressure, MPa",
    mean: "mean",
    cycle_peaks: "cycle peaks",
    energy_title: "Energy per cycle",
    cycle: "Cycle",
    energy_kj: "Energy, kJ",
    lift_energy: "hydraulic work of the lift",
    stored_energy: "stored when lowering",
    returned_energy: "returned on the lift",
    mve_title: "Model vs experiment: piston-side pressure",
    model: "model",
    experiment: "experiment",
    scatter_title: "Cycle peaks: model vs experiment (Table 2 as a picture)",
    experiment_mpa: "Experiment, peak pressure, MPa",
    model_mpa: "Model, peak pressure, MPa",
    regression: "regression",
    identity: "model = experiment",
    sweep_title: "Design sweep over accumulator volume V0 and precharge P0",
    sweep_peak_title: "Peak piston-side pressure",
    sweep_energy_title: "Recovered energy per cycle",
    v0_l: "Accumulator volume V0, L",
    recovered_kj: "Recovered energy, kJ",
    mpa: "MPa",
};

static RU: Text = Text {
    time_s: "Время t, с",
    phi_rad: "Угол поворота стрелы φ, рад",
    sin_beta: "sin β",
    fig3_title: "Зависимость sin β от угла поворота стрелы φ (рис. 3)",
    fig4_title: "Угол поворота стрелы φ во времени (рис. 4)",
    fig5_title: "Давление в поршневой гидролинии p(t) (рис. 5)",
    pressure_mpa: "Давление, МПа",
    without_acc: "без аккумулятора",
    with_acc: "с аккумулятором",
    acc_pressure: "давление в аккумуляторе P_A",
    run_title: "Запуск",
    piston: "поршневая полость p",
    accumulator: "аккумулятор P_A",
    peaks: "пики циклов",
    lift: "подъём",
    lower: "опускание",
    hold: "удержание",
    box_title: "Пиковое давление за цикл (табл. 1 в виде графика)",
    peak_mpa: "Пиковое давление, МПа",
    mean: "среднее",
    cycle_peaks: "пики циклов",
    energy_title: "Энергия за цикл",
    cycle: "Цикл",
    energy_kj: "Энергия, кДж",
    lift_energy: "гидравлическая работа подъёма",
    stored_energy: "запасено при опускании",
    returned_energy: "возвращено при подъёме",
    mve_title: "Модель и эксперимент: давление в поршневой полости",
    model: "модель",
    experiment: "эксперимент",
    scatter_title: "Пики циклов: модель и эксперимент (табл. 2 в виде графика)",
    experiment_mpa: "Эксперимент, пиковое давление, МПа",
    model_mpa: "Модель, пиковое давление, МПа",
    regression: "регрессия",
    identity: "модель = эксперимент",
    sweep_title: "Расчёт по объёму V0 и давлению зарядки P0 аккумулятора",
    sweep_peak_title: "Пиковое давление в поршневой полости",
    sweep_energy_title: "Рекуперированная энергия за цикл",
    v0_l: "Объём аккумулятора V0, л",
    recovered_kj: "Рекуперированная энергия, кДж",
    mpa: "МПа",
};

/// The labels of `lang`.
pub(crate) fn text(lang: Lang) -> &'static Text {
    match lang {
        Lang::En => &EN,
        Lang::Ru => &RU,
    }
}

/// `value` with `decimals` digits after the separator: a point in English, a comma in Russian.
pub(crate) fn num(lang: Lang, value: f64, decimals: usize) -> String {
    let s = format!("{value:.decimals$}");
    let s = if s == format!("-{:.decimals$}", 0.0) {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    };
    match lang {
        Lang::En => s,
        Lang::Ru => s.replace('.', ","),
    }
}
