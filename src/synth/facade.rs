//! Facade layout of a building face: floors, punched windows or ribbon windows, curtain walls
//! with mullions, ground-floor shopfronts with piers and sign bands, floor-slab bands, brick
//! courses (0.075 m courses of 0.225 m bricks in stretcher bond) or panel joints, and stains.
//! Each window gets a tag (a hash of building, face, column and floor) that the renderer uses
//! for the room-to-room spread of indoor temperature.

use super::floor::floor_f64;
use super::materials::Family;
use super::pattern::{band, stripes, with_detail, Sample};
use super::rng::{fbm2, hash32};
use super::scene::Building;

/// The sample on face `face` (0..4 walls) of `b` at horizontal position `u` (m from the face's
/// start) and height `z`, footprints `fu`, `fz` (m).
#[allow(clippy::too_many_arguments)]
pub fn facade_sample(
    seed: u32,
    b: &Building,
    face: u8,
    face_len: f64,
    u: f64,
    z: f64,
    fu: f64,
    fz: f64,
) -> Sample {
    let st = &b.style;
    let salt = (b.salt as u32) ^ ((b.salt >> 32) as u32);
    let fp = fu.max(fz);
    // Wall texture: base value, stains, joints.
    let stain = with_detail(3.0, fp, |d| {
        (fbm2(
            seed ^ salt ^ face as u32,
            (u / 3.0) as f32,
            (z / 3.0) as f32,
        ) - 0.5)
            * d
    });
    let mut wall = st.wall_mix + 0.45 * stain;
    if st.joints {
        let joint = match st.wall {
            Family::Brick => {
                let course = floor_f64(z / 0.075);
                let off = if (course as i64) % 2 == 0 {
                    0.0
                } else {
                    0.1125
                };
                1.0 - (1.0 - stripes(z, 0.075, 0.13, 0.0, fz))
                    * (1.0 - stripes(u + off, 0.225, 0.04, 0.0, fu))
            }
            Family::Cladding => stripes(u, 0.6, 0.04, 0.0, fu),
            _ => {
                1.0 - (1.0 - stripes(u, 1.2, 0.015, 0.0, fu))
                    * (1.0 - stripes(z, 0.6, 0.03, 0.0, fz))
            }
        };
        // Brick: mortar is the light variant; panels: dark joints.
        wall = if st.wall == Family::Brick {
            wall * (1.0 - joint)
        } else {
            wall + (1.0 - wall) * joint * 0.7
        };
    }
    let mut s = Sample::plain(st.wall, wall);
    if z >= b.height - 0.4 {
        // Parapet coping.
        return Sample::plain(st.wall, 0.15);
    }
    if z < st.ground_h {
        if st.shopfront {
            // Piers every ~6 m, glazing from 0.3 m to 0.9 m below the floor above, a sign band.
            let bay = 6.0;
            let pier = stripes(u, bay, 0.6 / bay, -0.3, fu);
            let glass = band(z, 0.3, st.ground_h - 0.95, fz) * (1.0 - pier);
            let shop = floor_f64(u / bay) as i64 as u32;
            let tag = hash32(salt ^ hash32(shop ^ (face as u32) << 20));
            s = s.overlay(st.glass, 0.2, glass);
            s.tag = tag | 1;
            if !tag.is_multiple_of(3) {
                let sign = band(z, st.ground_h - 0.85, st.ground_h - 0.25, fz) * (1.0 - pier);
                s = s.overlay(Family::Sign, 0.5, sign);
            }
            return s;
        }
        return windows(s, b, face, face_len, u, z, 0.0, st.ground_h, fu, fz, salt);
    }
    let floor = floor_f64((z - st.ground_h) / st.floor_h);
    let z0 = st.ground_h + floor * st.floor_h;
    // Floor-slab band.
    let slab = band(z - z0, 0.0, 0.3, fz);
    s.base_mix = (s.base_mix + 0.25 * slab).clamp(0.0, 1.0);
    if st.curtain {
        let mullion = 1.0
            - (1.0 - stripes(u, 1.5, 0.08 / 1.5, -0.04, fu)) * (1.0 - band(z - z0, 0.0, 0.35, fz));
        let tag = hash32(
            salt ^ hash32(
                (floor_f64(u / 1.5) as i64 as u32) ^ ((floor as u32) << 12) ^ (face as u32) << 24,
            ),
        );
        let mut s = Sample::plain(Family::Cladding, 0.3).overlay(st.glass, 0.8, 1.0 - mullion);
        s.tag = tag | 1;
        return s;
    }
    windows(s, b, face, face_len, u, z, z0, st.floor_h, fu, fz, salt)
}

#[allow(clippy::too_many_arguments)]
fn windows(
    s: Sample,
    b: &Building,
    face: u8,
    face_len: f64,
    u: f64,
    z: f64,
    z0: f64,
    floor_h: f64,
    fu: f64,
    fz: f64,
    salt: u32,
) -> Sample {
    let st = &b.style;
    let n = floor_f64((face_len - 1.0) / st.win_spacing);
    if n < 1.0 || floor_h < st.sill + 0.5 {
        return s;
    }
    let margin = 0.5 * (face_len - n * st.win_spacing);
    let col = floor_f64((u - margin) / st.win_spacing);
    if col < 0.0 || col >= n {
        return s;
    }
    let uc = u - margin - col * st.win_spacing - 0.5 * (st.win_spacing - st.win_w);
    let win_h = st.win_h.min(floor_h - st.sill - 0.3);
    let zw = z - z0 - st.sill;
    // Glass pane, minus a central mullion on wide windows and a transom on tall ones.
    let mut cov = band(uc, 0.0, st.win_w, fu) * band(zw, 0.0, win_h, fz);
    if st.win_w > 1.3 {
        cov *= 1.0 - band(uc, 0.5 * st.win_w - 0.04, 0.5 * st.win_w + 0.04, fu);
    }
    if win_h > 1.5 {
        cov *= 1.0 - band(zw, 0.72 * win_h - 0.04, 0.72 * win_h + 0.04, fz);
    }
    // Frame (6 cm) and a 10 cm concrete sill below: the wall's other variant.
    let frame = (band(uc, -0.06, st.win_w + 0.06, fu) * band(zw, -0.06, win_h + 0.06, fz) - cov)
        .max(0.0)
        + band(uc, -0.1, st.win_w + 0.1, fu) * band(zw, -0.16, -0.06, fz);
    let floor = ((z0 / floor_h.max(0.1)).round()) as u32;
    let tag = hash32(salt ^ hash32((col as u32) ^ (floor << 10) ^ ((face as u32) << 20)));
    let mut s = s;
    let frame_mix = if salt & 1 == 0 { 0.0 } else { 1.0 };
    s.base_mix += (frame_mix - s.base_mix) * frame.min(1.0);
    let mut s = s.overlay(st.glass, (tag & 0xff) as f32 / 255.0 * 0.3, cov);
    s.tag = tag | 1;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::generate;

    #[test]
    fn facades_have_glass_and_wall() {
        let town = generate(2, 600.0);
        let mut glass = 0;
        let mut wall = 0;
        for b in town.buildings.iter().take(20) {
            let len = b.footprint[2] - b.footprint[0];
            let mut u = 0.05;
            while u < len {
                let mut z = 0.05;
                while z < b.height {
                    let s = facade_sample(town.texture_seed, b, 2, len, u, z, 0.0, 0.0);
                    assert!((0.0..=1.0).contains(&s.base_mix) && (0.0..=1.0).contains(&s.cover));
                    if s.cover > 0.5 {
                        glass += 1;
                    } else {
                        wall += 1;
                    }
                    z += 0.25;
                }
                u += 0.25;
            }
        }
        assert!(glass > 100 && wall > 100, "glass {glass} wall {wall}");
    }
}
