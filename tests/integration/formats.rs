//! The readers on small files in the real layouts of each format.

use std::path::Path;

use half::f16;
use ndarray::{Array1, Array2, ShapeBuilder};
use ndarray_npy::NpzWriter;
use submerge_core::input::TimeUnit;
use submerge_core::input::descriptors::{read_descriptor_file, rows_for_frames};
use submerge_core::input::frame_times::read_frame_times;
use submerge_core::input::ground_truth::{GtFormat, read_ground_truth};
use submerge_core::input::npy::npy_bytes;
use submerge_core::input::trajectory::read_multimap;
use submerge_core::timestamp::Nanos;

use crate::util::{TestDir, write};

#[test]
fn tum_submap_in_any_order_with_commas_and_comments() {
    let dir = TestDir::new();
    let p = write(
        dir.path(),
        "slam.txt",
        "# timestamp tx ty tz qx qy qz qw submap\n\
         2.5, 1, 2, 3, 0, 0, 0, 1, 7\n\
         \n\
         1.0 0 0 0 0 0 0 1 -3\n\
         2.0 0 0 0 0 0 0.7071068 0.7071068 7\n",
    );
    let t = read_multimap(&p, None).unwrap();
    let times: Vec<Nanos> = t.frames.iter().map(|f| f.timestamp).collect();
    assert_eq!(times, [1000, 2000, 2500].map(Nanos::from_millis));
    let ids: Vec<i64> = t.frames.iter().map(|f| f.submap).collect();
    assert_eq!(ids, vec![-3, 7, 7]);
    assert_eq!(t.frames[2].pose.translation.z, 3.0);
}

#[test]
fn tum_submap_errors_name_the_line() {
    let dir = TestDir::new();
    let p = write(dir.path(), "a.txt", "1 0 0 0 0 0 0 1 0\n2 0 0 0 0 0 0 1\n");
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "a.txt:2: expected timestamp tx ty tz qx qy qz qw submap (9 fields), found 8, as in a TUM file \
             without submap ids: give a folder with one TUM file per submap instead"
        ),
        "{e}"
    );
    let p = write(
        dir.path(),
        "b.txt",
        "1 0 0 0 0 0 0 1 0\n1 0 0 0 0 0 0 1 x\n",
    );
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(e.contains("b.txt:2: column 9 (submap)"), "{e}");
    let p = write(
        dir.path(),
        "t.txt",
        "1 0 0 0 0 0 0 1 0\n1e400 0 0 0 0 0 0 1 0\n",
    );
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("t.txt:2: column 1 (timestamp): \"1e400\" ns is out of range"),
        "{e}"
    );
    let p = write(dir.path(), "c.txt", "1 0 0 0 0 0 0 1 x\n");
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("c.txt:1: column 9 (submap): expected an integer submap id"),
        "{e}"
    );
    let p = write(dir.path(), "d.txt", "1 0 0 0 0 0 0 0 1\n");
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(e.contains("d.txt:1: expected a unit quaternion"), "{e}");
    let p = write(dir.path(), "e.txt", "# nothing\n");
    let e = read_multimap(&p, None).unwrap_err().to_string();
    assert!(e.contains("no data lines"), "{e}");
}

#[test]
fn folder_of_orbslam3_euroc_files_in_nanoseconds() {
    let dir = TestDir::new();
    let maps = dir.path().join("maps");
    // ORB-SLAM3's EuRoC writer: 1e9*t with six decimals, then x y z qx qy qz qw
    write(
        &maps,
        "f_map_3.txt",
        "1403636580863555584.000000 0.1 0.2 0.3 0 0 0 1\n1403636580913555456.000000 0.1 0.2 0.3 0 0 0 1\n",
    );
    write(
        &maps,
        "f_map_12.txt",
        "1403636579763555584.000000 1 2 3 0 0 0 1\n",
    );
    let t = read_multimap(&maps, None).unwrap();
    assert_eq!(t.frames.len(), 3);
    assert_eq!(t.frames[0].submap, 12);
    assert_eq!(t.frames[0].timestamp, Nanos(1_403_636_579_763_555_584));
    assert_eq!(t.frames[1].submap, 3);
    assert_eq!(
        t.frames[2].timestamp - t.frames[1].timestamp,
        Nanos(49_999_872)
    );
    // seconds forced on nanoseconds: beyond any plausible clock, refused at the line
    let e = read_multimap(&maps, Some(TimeUnit::Seconds))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("f_map_3.txt:1: column 1 (timestamp)") && e.contains("out of range"),
        "{e}"
    );
    // a relative clock starting at 0 (KITTI) stays in seconds
    let rel = dir.path().join("rel");
    write(&rel, "map0.txt", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n");
    write(&rel, "map1.txt", "5.0 0 0 0 0 0 0 1\n");
    let t = read_multimap(&rel, None).unwrap();
    assert_eq!(t.frames.last().unwrap().timestamp, Nanos::from_seconds(5));
    // names without a number, and two files with one number
    write(&rel, "notes.txt", "0.2 0 0 0 0 0 0 1\n");
    let e = read_multimap(&rel, None).unwrap_err().to_string();
    assert!(
        e.contains("notes.txt: expected a number in the file name"),
        "{e}"
    );
    std::fs::remove_file(rel.join("notes.txt")).unwrap();
    write(&rel, "map01.txt", "0.3 0 0 0 0 0 0 1\n");
    let e = read_multimap(&rel, None).unwrap_err().to_string();
    assert!(e.contains("submap id 1 is also the id of"), "{e}");
}

#[test]
fn nclt_ground_truth_with_nan_rows_and_rpy() {
    let dir = TestDir::new();
    // groundtruth_<date>.csv: utime,x,y,z,roll,pitch,yaw; no header, a NaN row
    let p = write(
        dir.path(),
        "groundtruth_2012-01-08.csv",
        "1326030975726043,nan,nan,nan,nan,nan,nan\n\
         1326030975826043,-0.0135,0.0110,-0.0097,0.0210,-0.0060,1.25\n\
         1326030975926043,0.5,0.25,0.0,0.0,0.0,-3.0\n",
    );
    let (gt, fmt) = read_ground_truth(&p, None, None).unwrap();
    assert_eq!(fmt, GtFormat::Nclt);
    assert_eq!(gt.len(), 2);
    assert_eq!(gt.skipped_rows, 1);
    assert_eq!(gt.timestamps[0], Nanos(1_326_030_975_826_043_000));
    let expected = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), 1.25)
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), -0.0060)
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.0210);
    let got = gt.poses[0].rotation.to_rotation_matrix();
    assert!((got.matrix() - expected.matrix()).abs().max() < 1e-12);
    assert_eq!(gt.poses[1].translation.x, 0.5);
}

#[test]
fn newer_college_ground_truth() {
    let dir = TestDir::new();
    let p = write(
        dir.path(),
        "registered_poses.csv",
        "#sec,nsec,x,y,z,qx,qy,qz,qw\n\
         1583836591,152386000,-0.0024,0.0021,0.0007,0.0,0.0,0.0,1.0\n\
         1583836591,252385000,0.1,0.2,0.3,0.0,0.0,0.7071068,0.7071068\n",
    );
    let (gt, fmt) = read_ground_truth(&p, None, None).unwrap();
    assert_eq!(fmt, GtFormat::NewerCollege);
    assert_eq!(gt.len(), 2);
    assert_eq!(gt.timestamps[1], Nanos(1_583_836_591_252_385_000));
    assert!((gt.poses[1].rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    // the same rows without the header are still recognised
    let p = write(
        dir.path(),
        "nc.csv",
        "1583836591,152386000,-0.0024,0.0021,0.0007,0.0,0.0,0.0,1.0\n",
    );
    assert_eq!(
        read_ground_truth(&p, None, None).unwrap().1,
        GtFormat::NewerCollege
    );
}

#[test]
fn format_detection_and_explicit_formats() {
    let dir = TestDir::new();
    let tum = write(
        dir.path(),
        "gt.txt",
        "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n",
    );
    assert_eq!(
        read_ground_truth(&tum, None, None).unwrap().1,
        GtFormat::Tum
    );
    let euroc = write(
        dir.path(),
        "data.csv",
        "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n\
         1403636580863555584,1,2,3,1,0,0,0\n",
    );
    let (gt, f) = read_ground_truth(&euroc, None, None).unwrap();
    assert_eq!(f, GtFormat::Euroc);
    assert_eq!(gt.poses[0].translation.y, 2.0);
    // an unknown layout asks for --gt-format
    let odd = write(dir.path(), "odd.txt", "1 2 3 4 5\n");
    let e = read_ground_truth(&odd, None, None).unwrap_err().to_string();
    assert!(e.contains("`gt_format`"), "{e}");
    // a TUM file given as KITTI: the line and the count
    let e = read_ground_truth(&tum, Some(GtFormat::Kitti), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("gt.txt:1: expected 12 numbers (KITTI: a row-major 3x4 pose matrix), found 8"),
        "{e}"
    );
    // a TUM file given as EuRoC: stamps that are plausible seconds are refused
    let e = read_ground_truth(&tum, Some(GtFormat::Euroc), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gt.txt:1: expected EuRoC timestamps in nanoseconds (above 1e10), found all below 1e10 (the first 1.0)")
            && e.contains("`gt_format` tum"),
        "{e}"
    );
    // KITTI poses need times
    let kitti = write(dir.path(), "k/00.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
    // ... given as TUM: named; given as their own times file: one field per line expected
    let e = read_ground_truth(&kitti, Some(GtFormat::Tum), None)
        .unwrap_err()
        .to_string();
    assert!(e.ends_with("00.txt:1: expected TUM: timestamp tx ty tz qx qy qz qw (8 fields), found 12, as KITTI poses have: give `gt_format` kitti"), "{e}");
    let e = read_ground_truth(&kitti, Some(GtFormat::Kitti), Some(&kitti))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with(
            "00.txt:1: expected one time in seconds per line (KITTI's times.txt), found 12 fields"
        ),
        "{e}"
    );
    let times_only = write(dir.path(), "k/times_only.txt", "0.0\n0.1\n");
    let e = read_ground_truth(&times_only, None, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(
            "a line of 1 field (a list of times? KITTI poses go to `gt`, their times to `gt_times`)"
        ),
        "{e}"
    );
    let e = read_ground_truth(&kitti, None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`gt_times`"), "{e}");
    let times = write(dir.path(), "k/t.txt", "0.0\n0.1\n");
    let e = read_ground_truth(&kitti, Some(GtFormat::Kitti), Some(&times))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected as many poses as timestamps"), "{e}");
    // duplicate ground-truth timestamps: the earliest line is kept, the others reported
    let dup = write(
        dir.path(),
        "dup.txt",
        "2.0 5 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n",
    );
    let (gt, _) = read_ground_truth(&dup, None, None).unwrap();
    assert_eq!(
        gt.timestamps,
        vec![Nanos::from_seconds(1), Nanos::from_seconds(2)]
    );
    assert_eq!(
        gt.warnings(&dup),
        vec![format!(
            "{}: 1 row repeating an earlier timestamp skipped (the first at line 3)",
            dup.display()
        )]
    );
    assert_eq!(gt.poses[0].translation.x, 0.0);
    assert_eq!(gt.duplicate_rows, vec![3]);
    assert!("bogus".parse::<GtFormat>().is_err());
}

fn write_half_npy(path: &Path, rows: usize, cols: usize, values: &[f32]) {
    let data: Vec<u8> = values
        .iter()
        .flat_map(|v| f16::from_f32(*v).to_le_bytes())
        .collect();
    let bytes = npy_bytes("<f2", false, &format!("({rows}, {cols})"), &data);
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn descriptors_npy_orders_and_types() {
    let dir = TestDir::new();
    let c = Array2::from_shape_fn((3, 2), |(i, j)| (10 * i + j) as f32);
    let f = Array2::from_shape_fn((3, 2).f(), |(i, j)| (10 * i + j) as f64);
    ndarray_npy::write_npy(dir.path().join("c.npy"), &c).unwrap();
    ndarray_npy::write_npy(dir.path().join("f.npy"), &f).unwrap();
    write_half_npy(
        &dir.path().join("h.npy"),
        3,
        2,
        &[0.0, 1.0, 10.0, 11.0, 20.0, 21.0],
    );
    for name in ["c.npy", "f.npy", "h.npy"] {
        let d = read_descriptor_file(&dir.path().join(name)).unwrap();
        assert_eq!((d.matrix.rows(), d.matrix.dim()), (3, 2), "{name}");
        assert_eq!(
            d.matrix.as_dense().unwrap().row_f64(2),
            vec![20.0, 21.0],
            "{name}"
        );
        assert!(d.timestamps.is_none());
        let e = rows_for_frames(&d, &[Nanos(0), Nanos::from_seconds(1)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected one descriptor row per trajectory frame (2 frames), found 3 rows"),
            "{e}"
        );
    }
    let bad = Array2::from_shape_vec((2, 2), vec![1.0f32, f32::NAN, 0.0, 1.0]).unwrap();
    ndarray_npy::write_npy(dir.path().join("nan.npy"), &bad).unwrap();
    let e = read_descriptor_file(&dir.path().join("nan.npy"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nan.npy: row 0, column 1: expected finite descriptor values"),
        "{e}"
    );
    // float64 values whose squared norm overflows (no distance can be computed for them)
    let huge = Array2::from_shape_vec((2, 2), vec![1.0f64, 0.0, 1e200, 1e200]).unwrap();
    ndarray_npy::write_npy(dir.path().join("huge.npy"), &huge).unwrap();
    let e = read_descriptor_file(&dir.path().join("huge.npy"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("huge.npy: row 1: expected descriptor values whose squared norm fits a double"),
        "{e}"
    );
    let ints = Array2::from_shape_vec((1, 2), vec![1i32, 2]).unwrap();
    ndarray_npy::write_npy(dir.path().join("int.npy"), &ints).unwrap();
    let e = read_descriptor_file(&dir.path().join("int.npy"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("found dtype <i4"), "{e}");
}

#[test]
fn descriptors_npz_matched_by_timestamp() {
    let dir = TestDir::new();
    let p = dir.path().join("d.npz");
    let mut npz = NpzWriter::new(std::fs::File::create(&p).unwrap());
    // rows in another order than the frames, timestamps in ns, one extra image
    let desc = Array2::from_shape_vec((4, 1), vec![3.0f32, 1.0, 2.0, 9.0]).unwrap();
    let times = Array1::from(vec![
        3_000_000_100i64 + 1_400_000_000_000_000_000,
        1_000_000_000 + 1_400_000_000_000_000_000,
        2_000_000_300 + 1_400_000_000_000_000_000,
        9_000_000_000 + 1_400_000_000_000_000_000,
    ]);
    npz.add_array("descriptors", &desc).unwrap();
    npz.add_array("timestamps", &times).unwrap();
    npz.finish().unwrap();
    let d = read_descriptor_file(&p).unwrap();
    // int64 nanoseconds are read exactly (a double would move them by up to 128 ns)
    let exact: Vec<Nanos> = times.iter().map(|&t| Nanos(t)).collect();
    assert_eq!(d.timestamps.as_deref(), Some(&exact[..]));
    // np.savez stores its members uncompressed: the descriptors are mapped in place
    assert!(d.matrix.is_mapped());
    let c = dir.path().join("c.npz");
    let mut npz = NpzWriter::new_compressed(std::fs::File::create(&c).unwrap());
    npz.add_array("descriptors", &desc).unwrap();
    npz.add_array("timestamps", &times).unwrap();
    npz.finish().unwrap();
    let compressed = read_descriptor_file(&c).unwrap();
    assert!(!compressed.matrix.is_mapped());
    for r in 0..4 {
        assert_eq!(
            compressed.matrix.as_dense().unwrap().row_f64(r),
            d.matrix.as_dense().unwrap().row_f64(r)
        );
    }
    let at = |s: i64| Nanos::from_seconds(1_400_000_000 + s);
    let frames = [at(1), at(2), at(3)];
    let rows = rows_for_frames(&d, &frames).unwrap();
    assert_eq!(rows, vec![1, 2, 0]);
    let e = rows_for_frames(&d, &[at(1), at(4)])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("found none within 1 ms for 1 of 2 frames (the first at t = 1400000004 s)")
            && e.contains(
                "the file's timestamps span 1400000001 .. 1400000009 s, the frames' 1400000001 .. 1400000004 s"
            ),
        "{e}"
    );
    // float64 seconds: each double's exact value, to the nearest nanosecond (the double
    // nearest 1403715572.212143183 is 1403715572.2121431827545166015625)
    let f = dir.path().join("f.npz");
    let mut npz = NpzWriter::new(std::fs::File::create(&f).unwrap());
    let seconds: f64 = "1403715572.212143183".parse().unwrap();
    npz.add_array("descriptors", &desc.slice(ndarray::s![..2, ..]).to_owned())
        .unwrap();
    npz.add_array("timestamps", &Array1::from(vec![seconds, 0.1]))
        .unwrap();
    npz.finish().unwrap();
    assert_eq!(
        read_descriptor_file(&f).unwrap().timestamps.unwrap(),
        vec![Nanos(1_403_715_572_212_143_183), Nanos(100_000_000)]
    );
    // an archive without timestamps: one row per frame, as a .npy file
    let q = dir.path().join("untimed.npz");
    let mut npz = NpzWriter::new(std::fs::File::create(&q).unwrap());
    npz.add_array("descriptors", &desc).unwrap();
    npz.finish().unwrap();
    let u = read_descriptor_file(&q).unwrap();
    assert!(u.timestamps.is_none());
    assert_eq!(
        u.matrix.as_dense().unwrap().row_f64(2),
        d.matrix.as_dense().unwrap().row_f64(2)
    );
    let four = [at(1), at(2), at(3), at(4)];
    assert_eq!(rows_for_frames(&u, &four).unwrap(), vec![0, 1, 2, 3]);
    // an archive without descriptors
    let q = dir.path().join("bad.npz");
    let mut npz = NpzWriter::new(std::fs::File::create(&q).unwrap());
    npz.add_array("features", &desc).unwrap();
    npz.finish().unwrap();
    let e = read_descriptor_file(&q).unwrap_err().to_string();
    assert!(
        e.contains("expected an array 'descriptors' (and 'timestamps')") && e.contains("features"),
        "{e}"
    );
}

#[test]
fn frame_time_lists() {
    let dir = TestDir::new();
    let ns = write(
        dir.path(),
        "MH01.txt",
        "1403636579763555584\n1403636579813555456\n",
    );
    let t = read_frame_times(&ns).unwrap();
    assert_eq!(t[1] - t[0], Nanos(49_999_872));
    let kitti = write(dir.path(), "times.txt", "0.000000e+00\n1.037359e-01\n");
    assert_eq!(read_frame_times(&kitti).unwrap()[1], Nanos(103_735_900));
    let rgb = write(
        dir.path(),
        "rgb.txt",
        "# color images\n1311868164.363181 rgb/1311868164.363181.png\n",
    );
    assert_eq!(
        read_frame_times(&rgb).unwrap(),
        vec![Nanos(1_311_868_164_363_181_000)]
    );
}
