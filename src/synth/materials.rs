//! Surface materials: solar absorptance, thermal emissivity, the body behind the surface
//! (layers, back condition) and latent-heat and convection factors.
//!
//! Values are textbook figures, not tuned per time of day: absorptance = 1 − albedo and
//! emissivities from T. R. Oke, *Boundary Layer Climates* (2nd ed., 1987), Tables 1.1 and 1.2
//! (asphalt albedo 0.05–0.20, ε 0.95; concrete 0.10–0.35, ε 0.71–0.90; brick 0.20–0.40,
//! ε 0.90–0.92; grass 0.16–0.26, ε 0.90–0.95; glass ε 0.87–0.94; painted surfaces per colour);
//! conductivities and volumetric heat capacities from Oke Table 2.1 and F. P. Incropera &
//! D. P. DeWitt, *Fundamentals of Heat and Mass Transfer*, Appendix A (asphalt k ≈ 0.75 W/mK,
//! ρc ≈ 1.95 MJ/m³K; concrete 1.4–1.7 and 2.1; brick 0.7–0.9 and 1.4–1.6; moist soil 1.0–1.6 and
//! 2.0–3.0; EPS 0.035 and 0.03; steel 50 and 3.9; glass 1.0 and 2.0); the interior surface film
//! 7.7 W/m²K (0.13 m²K/W, ISO 6946); glazing-cavity conductances from ISO 10077 (air-filled
//! double glazing ≈ 3 W/m²K across the gap). Latent heat: evapotranspiration is modelled as a
//! fixed share of the absorbed shortwave (a Priestley–Taylor-like partition: well-watered grass
//! and leaves turn roughly half the available energy into latent heat by day).
//!
//! The ego car's hood is calibrated on the real camera's car instead: the real drive frames
//! (`../shared/data/thermal/fieldscale-drive`, the same lab's vehicle) show the hood at about
//! 72 °C (4 400–4 700 counts at the sensor's calibration, `data/README.md`), which an
//! effective 100 °C engine bay behind a 50 W/m²K film (the block's radiation and the hot
//! under-hood air) reproduces with the moving hood's forced convection outside; the earlier
//! 85 °C behind 12 W/m²K gave 41 °C.
//!
//! A *family* groups two variants that differ in absorptance (aged and fresh asphalt, mortar and
//! brick, …): the renderer interpolates between the two computed temperatures with a procedural
//! texture, so texture contrast comes from the energy balance (large in the sun, vanishing at
//! night) rather than being painted.

/// One homogeneous layer of a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    /// Thermal conductivity, W/(m·K).
    pub conductivity: f64,
    /// Volumetric heat capacity ρc, J/(m³·K).
    pub heat_capacity: f64,
    /// Thickness in metres; `f64::INFINITY` for a semi-infinite last layer.
    pub thickness: f64,
}

impl Layer {
    const fn new(conductivity: f64, heat_capacity: f64, thickness: f64) -> Self {
        Self {
            conductivity,
            heat_capacity,
            thickness,
        }
    }

    /// Thermal effusivity √(kρc), J/(m²·K·s^½).
    pub fn effusivity(&self) -> f64 {
        (self.conductivity * self.heat_capacity).sqrt()
    }
}

/// The temperature a body's back film couples to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BackTemperature {
    /// The buildings' indoor air (`Weather::interior_c`).
    Interior,
    /// The outdoor air, following its daily curve.
    Air,
    /// The daily mean of the outdoor air (sewers, ground below a lid).
    DailyMeanAir,
    /// A fixed temperature in °C (an engine bay, a human body).
    Fixed(f64),
}

/// What lies behind the last layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Back {
    /// The last layer is semi-infinite (the ground, a thick tree trunk).
    SemiInfinite,
    /// A film of conductance `conductance` (W/m²K) to `temperature`.
    Film {
        /// Film conductance, W/m²K.
        conductance: f64,
        /// What it couples to.
        temperature: BackTemperature,
    },
}

/// The body behind a surface: layers from the surface inwards, then the back condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Layers, surface first.
    pub layers: &'static [Layer],
    /// The back condition.
    pub back: Back,
}

/// A heat source inside the body, W per m² of surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InternalHeat {
    /// None.
    None,
    /// Always on (a traffic signal head).
    Constant(f64),
    /// On while the sun is below the horizon (a street lamp).
    Night(f64),
}

/// A surface material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Name for reports.
    pub name: &'static str,
    /// Solar absorptance a = 1 − albedo.
    pub absorptance: f64,
    /// Thermal (longwave and in-band) emissivity ε.
    pub emissivity: f64,
    /// Share of the absorbed shortwave that leaves as latent heat (evapotranspiration).
    pub latent_fraction: f64,
    /// Multiplier on the flat-plate convection coefficient (small leaves, a moving hood).
    pub convection_factor: f64,
    /// Share of the reflected radiance that is mirror-like (glass, metal) rather than diffuse.
    pub specular: f64,
    /// The body behind the surface.
    pub body: Body,
    /// Internal heat source.
    pub internal: InternalHeat,
}

macro_rules! layers {
    ($name:ident = [$(($k:expr, $c:expr, $d:expr)),* $(,)?]) => {
        const $name: &[Layer] = &[$(Layer::new($k, $c, $d)),*];
    };
}

const INF: f64 = f64::INFINITY;
layers!(ROAD = [(0.75, 1.95e6, 0.08), (1.3, 1.9e6, INF)]);
layers!(SLAB = [(1.5, 2.1e6, 0.12), (1.0, 2.0e6, INF)]);
layers!(PAVERS = [(1.1, 1.9e6, 0.06), (0.6, 1.5e6, 0.04), (1.3, 1.9e6, INF)]);
layers!(GRASS = [(0.08, 0.4e6, 0.02), (1.2, 2.5e6, INF)]);
layers!(SOIL = [(0.9, 2.2e6, INF)]);
layers!(IRON_LID = [(50.0, 3.6e6, 0.025)]);
layers!(BRICK_WALL = [(0.8, 1.5e6, 0.22), (0.5, 1.3e6, 0.015)]);
layers!(CONCRETE_WALL = [(1.6, 2.2e6, 0.2), (0.035, 3.0e4, 0.05), (0.5, 1.3e6, 0.01)]);
layers!(ETICS = [(0.8, 1.6e6, 0.01), (0.035, 3.0e4, 0.10), (1.6, 2.2e6, 0.18)]);
layers!(
    CLADDING = [
        (50.0, 3.9e6, 0.001),
        (0.18, 1.2e3, 0.03),
        (0.04, 5.0e4, 0.10),
        (1.6, 2.2e6, 0.15)
    ]
);
layers!(GLASS_SINGLE = [(1.0, 2.0e6, 0.006)]);
layers!(
    GLASS_DOUBLE = [
        (1.0, 2.0e6, 0.006),
        (0.048, 1.2e3, 0.016),
        (1.0, 2.0e6, 0.006)
    ]
);
layers!(ROOF = [(0.2, 1.5e6, 0.005), (0.035, 3.0e4, 0.10), (1.6, 2.2e6, 0.2)]);
layers!(LEAF = [(0.5, 3.5e6, 0.0005)]);
layers!(WOOD = [(0.16, 1.4e6, INF)]);
layers!(STEEL_TUBE = [(50.0, 3.9e6, 0.004)]);
layers!(ALU_PLATE = [(200.0, 2.4e6, 0.002)]);
layers!(CAR_SHEET = [(50.0, 3.9e6, 0.0008)]);
layers!(CAR_GLASS = [(1.0, 2.0e6, 0.005)]);
layers!(TYRE = [(0.2, 1.7e6, 0.012)]);
layers!(FABRIC = [(0.04, 0.3e6, 0.004)]);
layers!(NONE = []);
layers!(HOOD = [(50.0, 3.9e6, 0.0008)]);

const fn film(conductance: f64, temperature: BackTemperature) -> Back {
    Back::Film {
        conductance,
        temperature,
    }
}
const INDOOR: Back = film(7.7, BackTemperature::Interior);

macro_rules! materials {
    ($($id:ident: $name:literal, a $a:expr, e $e:expr, $layers:ident, $back:expr
        $(, latent $l:expr)? $(, conv $cv:expr)? $(, spec $s:expr)? $(, heat $q:expr)?;)*) => {
        /// Identifies a material of the built-in table.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        #[allow(missing_docs)]
        pub enum MaterialId { $($id),* }

        const ALL_IDS: &[MaterialId] = &[$(MaterialId::$id),*];

        /// Every material, in `MaterialId` order.
        pub const MATERIALS: &[Material] = &[$(Material {
            name: $name,
            absorptance: $a,
            emissivity: $e,
            latent_fraction: 0.0 $(+ $l)?,
            convection_factor: 1.0 $(* $cv)?,
            specular: 0.0 $(+ $s)?,
            body: Body { layers: $layers, back: $back },
            internal: materials!(@heat $($q)?),
        }),*];
    };
    (@heat) => { InternalHeat::None };
    (@heat $q:expr) => { $q };
}

use BackTemperature::{Air, DailyMeanAir, Fixed};
materials! {
    AsphaltAged: "aged asphalt", a 0.85, e 0.95, ROAD, Back::SemiInfinite;
    AsphaltFresh: "fresh asphalt", a 0.93, e 0.95, ROAD, Back::SemiInfinite;
    PaintWhite: "white road paint", a 0.45, e 0.92, ROAD, Back::SemiInfinite;
    PaintYellow: "yellow road paint", a 0.55, e 0.92, ROAD, Back::SemiInfinite;
    ConcreteLight: "light concrete", a 0.55, e 0.92, SLAB, Back::SemiInfinite;
    ConcreteDark: "weathered concrete", a 0.70, e 0.93, SLAB, Back::SemiInfinite;
    PaverGrey: "grey pavers", a 0.62, e 0.93, PAVERS, Back::SemiInfinite;
    PaverRed: "red pavers", a 0.75, e 0.93, PAVERS, Back::SemiInfinite;
    GrassDry: "dry grass", a 0.74, e 0.96, GRASS, Back::SemiInfinite, latent 0.35;
    GrassGreen: "green grass", a 0.77, e 0.97, GRASS, Back::SemiInfinite, latent 0.6;
    Soil: "bare soil", a 0.82, e 0.95, SOIL, Back::SemiInfinite, latent 0.25;
    CastIron: "cast-iron lid", a 0.75, e 0.80, IRON_LID, film(3.0, DailyMeanAir), spec 0.3;
    Mortar: "mortar", a 0.60, e 0.93, BRICK_WALL, INDOOR;
    Brick: "red brick", a 0.72, e 0.93, BRICK_WALL, INDOOR;
    ConcreteWallLight: "light concrete wall", a 0.55, e 0.92, CONCRETE_WALL, INDOOR;
    ConcreteWallDark: "dark concrete wall", a 0.70, e 0.92, CONCRETE_WALL, INDOOR;
    RenderLight: "light render on insulation", a 0.30, e 0.91, ETICS, INDOOR;
    RenderDark: "dark render on insulation", a 0.60, e 0.91, ETICS, INDOOR;
    CladdingLight: "light painted metal cladding", a 0.45, e 0.88, CLADDING, INDOOR, spec 0.2;
    CladdingDark: "dark painted metal cladding", a 0.70, e 0.88, CLADDING, INDOOR, spec 0.2;
    GlassSingle: "single glazing", a 0.12, e 0.84, GLASS_SINGLE, INDOOR, spec 1.0;
    GlassSingleTinted: "tinted single glazing", a 0.30, e 0.84, GLASS_SINGLE, INDOOR, spec 1.0;
    GlassDouble: "double glazing", a 0.15, e 0.84, GLASS_DOUBLE, INDOOR, spec 1.0;
    GlassDoubleTinted: "tinted double glazing", a 0.35, e 0.84, GLASS_DOUBLE, INDOOR, spec 1.0;
    RoofLight: "light roof membrane", a 0.40, e 0.90, ROOF, INDOOR;
    RoofDark: "bitumen roof membrane", a 0.88, e 0.90, ROOF, INDOOR;
    Leaf: "leaves", a 0.50, e 0.97, LEAF, film(25.0, Air), latent 0.5, conv 2.0;
    Bark: "bark", a 0.80, e 0.95, WOOD, Back::SemiInfinite;
    SteelPainted: "painted steel", a 0.60, e 0.90, STEEL_TUBE, film(4.0, Air), spec 0.2;
    SteelGalvanized: "weathered galvanised steel", a 0.55, e 0.28, STEEL_TUBE, film(4.0, Air), spec 0.8;
    SignPaint: "painted aluminium sign", a 0.50, e 0.90, ALU_PLATE, film(13.0, Air), spec 0.2;
    LampHead: "street-lamp head", a 0.50, e 0.90, ALU_PLATE, film(5.0, Air), spec 0.2, heat InternalHeat::Night(150.0);
    SignalHead: "traffic-signal head", a 0.85, e 0.93, ALU_PLATE, film(5.0, Air), heat InternalHeat::Constant(60.0);
    CarWhite: "white car paint", a 0.30, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarSilver: "silver car paint", a 0.45, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarGrey: "grey car paint", a 0.65, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarBlack: "black car paint", a 0.92, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarRed: "red car paint", a 0.62, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarBlue: "blue car paint", a 0.75, e 0.90, CAR_SHEET, film(3.0, Air), spec 0.5;
    CarGlass: "car glazing", a 0.25, e 0.84, CAR_GLASS, film(4.0, Air), spec 1.0;
    Tyre: "tyre rubber", a 0.95, e 0.95, TYRE, film(2.0, Air);
    Clothing: "clothing", a 0.60, e 0.95, FABRIC, film(10.0, Fixed(34.0));
    Skin: "skin", a 0.60, e 0.98, NONE, film(30.0, Fixed(35.0));
    HoodPaint: "ego-car hood over the engine bay", a 0.45, e 0.90, HOOD, film(50.0, Fixed(100.0)), conv 1.5, spec 0.5;
}

impl MaterialId {
    /// The material's properties.
    pub fn get(self) -> &'static Material {
        &MATERIALS[self as usize]
    }

    /// Every material id in table order.
    pub fn all() -> impl Iterator<Item = MaterialId> {
        ALL_IDS.iter().copied()
    }
}

/// Which part of the solar forcing a channel receives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Exposure {
    /// Direct beam (with the texel's shadowing) plus diffuse and reflected light.
    Full,
    /// Diffuse and reflected light only: the shaded inside of a leaf clump.
    DiffuseOnly,
}

/// A simulated temperature channel: a material under an exposure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Channel {
    /// The material.
    pub material: MaterialId,
    /// Its exposure.
    pub exposure: Exposure,
}

impl Channel {
    /// A fully exposed channel of `material`.
    pub const fn full(material: MaterialId) -> Self {
        Self {
            material,
            exposure: Exposure::Full,
        }
    }
}

macro_rules! families {
    ($($id:ident: $lo:expr, $hi:expr;)*) => {
        /// A pair of channels between which the renderer interpolates with a texture.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        #[allow(missing_docs)]
        pub enum Family { $($id),* }

        impl Family {
            /// Every family.
            pub const ALL: &'static [Family] = &[$(Family::$id),*];

            /// The (texture 0, texture 1) channels.
            pub fn channels(self) -> (Channel, Channel) {
                match self { $(Family::$id => ($lo, $hi)),* }
            }
        }
    };
}

use MaterialId as M;
const fn full(m: MaterialId) -> Channel {
    Channel::full(m)
}
families! {
    Asphalt: full(M::AsphaltAged), full(M::AsphaltFresh);
    Paint: full(M::PaintWhite), full(M::PaintYellow);
    Concrete: full(M::ConcreteLight), full(M::ConcreteDark);
    Pavers: full(M::PaverGrey), full(M::PaverRed);
    Grass: full(M::GrassDry), full(M::GrassGreen);
    Soil: full(M::Soil), full(M::Soil);
    Iron: full(M::CastIron), full(M::CastIron);
    Brick: full(M::Mortar), full(M::Brick);
    ConcreteWall: full(M::ConcreteWallLight), full(M::ConcreteWallDark);
    Render: full(M::RenderLight), full(M::RenderDark);
    Cladding: full(M::CladdingLight), full(M::CladdingDark);
    GlassSingle: full(M::GlassSingle), full(M::GlassSingleTinted);
    GlassDouble: full(M::GlassDouble), full(M::GlassDoubleTinted);
    Roof: full(M::RoofLight), full(M::RoofDark);
    Canopy: Channel { material: M::Leaf, exposure: Exposure::DiffuseOnly }, full(M::Leaf);
    Bark: full(M::Bark), full(M::Bark);
    SteelPainted: full(M::SteelPainted), full(M::SteelPainted);
    SteelGalvanized: full(M::SteelGalvanized), full(M::SteelGalvanized);
    Sign: full(M::SignPaint), full(M::SignPaint);
    Lamp: full(M::LampHead), full(M::LampHead);
    Signal: full(M::SignalHead), full(M::SignalHead);
}

impl Family {
    /// The number of distinct channels (1 when both variants are the same).
    pub fn channel_count(self) -> usize {
        let (a, b) = self.channels();
        if a == b {
            1
        } else {
            2
        }
    }

    /// Emissivity at texture value `mix` (linear between the variants).
    pub fn emissivity(self, mix: f32) -> f32 {
        let (a, b) = self.channels();
        let (ea, eb) = (a.material.get().emissivity, b.material.get().emissivity);
        (ea + (eb - ea) * mix as f64) as f32
    }

    /// Whether the family is hard ground on which water stands in puddles.
    pub fn impervious(self) -> bool {
        matches!(
            self,
            Family::Asphalt | Family::Paint | Family::Concrete | Family::Pavers | Family::Iron
        )
    }

    /// Specular share at texture value `mix`.
    pub fn specular(self, mix: f32) -> f32 {
        let (a, b) = self.channels();
        let (sa, sb) = (a.material.get().specular, b.material.get().specular);
        (sa + (sb - sa) * mix as f64) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_and_ids_agree() {
        assert_eq!(MATERIALS.len(), ALL_IDS.len());
        for (i, id) in MaterialId::all().enumerate() {
            assert_eq!(id as usize, i);
            let m = id.get();
            assert!((0.0..=1.0).contains(&m.absorptance), "{}", m.name);
            assert!((0.0..=1.0).contains(&m.emissivity), "{}", m.name);
            assert!((0.0..1.0).contains(&m.latent_fraction), "{}", m.name);
            let n = m.body.layers.len();
            for (k, l) in m.body.layers.iter().enumerate() {
                assert!(l.conductivity > 0.0 && l.heat_capacity > 0.0);
                let last_semi = k + 1 == n && m.body.back == Back::SemiInfinite;
                assert_eq!(l.thickness.is_infinite(), last_semi, "{}", m.name);
            }
            if m.body.back == Back::SemiInfinite {
                assert!(n > 0, "{}", m.name);
            }
        }
    }

    #[test]
    fn families_pair_darker_with_lighter() {
        for &f in Family::ALL {
            let (a, b) = f.channels();
            assert!(
                a.material.get().absorptance <= b.material.get().absorptance,
                "{f:?}"
            );
        }
    }
}
