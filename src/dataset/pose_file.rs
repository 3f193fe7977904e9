//! Reading STheReO-style pose files (`pose/global_pose.csv`, `pose/local_pose.csv`).
//!
//! Accepted layout (one pose per line, table rules of the dataset module: comma **or**
//! whitespace separated, `#` comments and blank lines skipped):
//!
//! | columns | meaning |
//! |---|---|
//! | 7 | `t, x, y, z, roll_deg, pitch_deg, yaw_deg` — STheReO (`t_sec, E_utm, N_utm, alt, …`) |
//! | 4 | `t, x, y, z` — attitude unknown, set to 0 |
//! | 8 | `t, x, y, z, qx, qy, qz, qw` — TUM trajectory format, quaternion converted to roll/pitch/yaw |
//!
//! - **Header:** if the first data line's first field is not a number, the line is a header
//!   and is skipped (its column names are not interpreted: the order above is fixed). A
//!   non-numeric field on any later line is an error naming the file and line.
//! - **Time:** seconds as a decimal number, converted to integer nanoseconds exactly
//!   ([`parse_seconds_to_ns`]). An integer of 15 or more digits without a decimal point is
//!   taken as nanoseconds already (10^14 s would be three million years, so this is
//!   unambiguous for real clocks).
//! - **Order:** times must not decrease (an error names the line); a row with the same time
//!   as the previous one is dropped and counted in [`PoseFile::duplicate_rows`].
//! - All values must be finite.

use std::path::Path;

use super::pose::{parse_seconds_to_ns, quaternion_to_rpy, wrap_angle, Pose, PoseTrack, TimedPose};
use super::table::{is_numeric, read_text, rows};
use crate::error::{Error, Result};

/// A parsed pose file.
#[derive(Debug, Clone)]
pub struct PoseFile {
    /// The poses, strictly increasing in time.
    pub track: PoseTrack,
    /// Whether a header line was found and skipped.
    pub had_header: bool,
    /// Rows dropped because their time equalled the previous row's.
    pub duplicate_rows: usize,
}

/// Reads and parses a pose file; errors name `path` (and the line, for malformed content).
pub fn read_pose_file(path: &Path) -> Result<PoseFile> {
    let text = read_text(path)?;
    parse_pose_text(&text, &path.display().to_string())
}

/// Parses pose-file text; `source_name` names it in errors.
pub fn parse_pose_text(text: &str, source_name: &str) -> Result<PoseFile> {
    let err =
        |line: usize, reason: String| Error::format_at(source_name, format!("line {line}"), reason);
    let mut poses: Vec<TimedPose> = Vec::new();
    let mut had_header = false;
    let mut duplicate_rows = 0;
    let mut columns: Option<usize> = None;
    for (index, row) in rows(text).enumerate() {
        if index == 0 && !row.fields.first().is_some_and(|f| is_numeric(f)) {
            had_header = true;
            continue;
        }
        let n = row.fields.len();
        if !matches!(n, 4 | 7 | 8) {
            return Err(err(
                row.line,
                format!("{n} fields; expected 7 (t,x,y,z,roll,pitch,yaw), 4 (t,x,y,z) or 8 (t,x,y,z,qx,qy,qz,qw)"),
            ));
        }
        match columns {
            None => columns = Some(n),
            Some(c) if c != n => {
                return Err(err(
                    row.line,
                    format!("{n} fields, but earlier lines have {c}"),
                ))
            }
            Some(_) => {}
        }
        let t = parse_time_ns(row.fields[0]).ok_or_else(|| {
            err(
                row.line,
                format!(
                    "time {:?} is not a non-negative number of seconds",
                    row.fields[0]
                ),
            )
        })?;
        let mut v = [0.0f64; 7];
        for (k, field) in row.fields[1..].iter().enumerate() {
            let x: f64 = field.parse().map_err(|_| {
                err(
                    row.line,
                    format!("field {} ({field:?}) is not a number", k + 2),
                )
            })?;
            if !x.is_finite() {
                return Err(err(
                    row.line,
                    format!("field {} ({field:?}) is not finite", k + 2),
                ));
            }
            v[k] = x;
        }
        let (roll, pitch, yaw) = match n {
            4 => (0.0, 0.0, 0.0),
            // Wrapped to (−π, π] as interpolated poses are, so that a frame at a row's time
            // and one a nanosecond later agree.
            7 => (
                wrap_angle(v[3].to_radians()),
                wrap_angle(v[4].to_radians()),
                wrap_angle(v[5].to_radians()),
            ),
            _ => quaternion_to_rpy(v[3], v[4], v[5], v[6])
                .ok_or_else(|| err(row.line, "quaternion has zero norm".into()))?,
        };
        if let Some(last) = poses.last() {
            if t < last.timestamp_ns {
                return Err(err(
                    row.line,
                    format!(
                        "time {} goes backwards (previous row is later)",
                        row.fields[0]
                    ),
                ));
            }
            if t == last.timestamp_ns {
                duplicate_rows += 1;
                continue;
            }
        }
        poses.push(TimedPose {
            timestamp_ns: t,
            pose: Pose {
                x: v[0],
                y: v[1],
                z: v[2],
                roll,
                pitch,
                yaw,
            },
        });
    }
    if poses.is_empty() {
        return Err(Error::format(source_name, "no pose rows"));
    }
    let track = PoseTrack::new(poses).expect("times checked strictly increasing above");
    Ok(PoseFile {
        track,
        had_header,
        duplicate_rows,
    })
}

/// Seconds (decimal) to ns; a long bare integer is already ns (see the module docs).
fn parse_time_ns(field: &str) -> Option<u64> {
    if field.len() >= 15 && field.bytes().all(|b| b.is_ascii_digit()) {
        return field.parse().ok();
    }
    parse_seconds_to_ns(field)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_of_rows_are_wrapped_like_interpolated_ones() {
        let body = "1566535440.0,0,0,0,0.0,0.0,359.0\n1566535441.0,1,0,0,0.0,0.0,359.0\n";
        let p = parse_pose_text(body, "w").unwrap().track.poses()[0].pose;
        assert!((p.yaw + 1f64.to_radians()).abs() < 1e-12, "{}", p.yaw);
    }

    #[test]
    fn header_and_no_header_give_the_same_track() {
        let body = "1566535440.0,352821.5,4025524.25,30.0,0.0,0.0,90.0\n\
                    1566535440.2,352822.5,4025524.25,30.0,0.0,0.0,90.0\n";
        let with = parse_pose_text(&format!("t_sec,E,N,alt,roll,pitch,yaw\n{body}"), "a").unwrap();
        let without = parse_pose_text(body, "b").unwrap();
        assert!(with.had_header && !without.had_header);
        assert_eq!(with.track.poses(), without.track.poses());
        let p = without.track.poses()[1];
        assert_eq!(p.timestamp_ns, 1_566_535_440_200_000_000);
        assert_eq!(p.pose.x, 352822.5);
        assert!((p.pose.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn whitespace_separated_and_ns_times() {
        let f = parse_pose_text(
            "1566535440000000000 1 2 3\n1566535440100000000\t2  3 4\n",
            "w",
        )
        .unwrap();
        assert_eq!(f.track.poses()[1].timestamp_ns, 1_566_535_440_100_000_000);
        assert_eq!(f.track.poses()[1].pose.z, 4.0);
    }

    #[test]
    fn malformed_lines_are_named() {
        let e = parse_pose_text("0,0,0,0\n1,0,x,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("p.csv (line 2)"), "{e}");
        let e = parse_pose_text("0,0,0,0\n\n1,0,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = parse_pose_text("0,0,0,0\n1,0,0,0,0,0,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = parse_pose_text("2,0,0,0\n1,0,0,0\n", "p.csv").unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("backwards"),
            "{e}"
        );
        let e = parse_pose_text("h\nh2\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = parse_pose_text("0,0,nan,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = parse_pose_text("t,x,y,z\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("no pose rows"), "{e}");
        let e = parse_pose_text("-1,0,0,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }

    #[test]
    fn duplicate_times_are_dropped_and_counted() {
        let f = parse_pose_text("0,0,0,0\n0,5,0,0\n1,1,0,0\n", "d").unwrap();
        assert_eq!(f.duplicate_rows, 1);
        assert_eq!(f.track.len(), 2);
        assert_eq!(f.track.poses()[0].pose.x, 0.0);
    }

    #[test]
    fn tum_quaternions() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let f = parse_pose_text(&format!("0 1 2 3 0 0 {s} {s}\n"), "tum").unwrap();
        assert!((f.track.poses()[0].pose.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
