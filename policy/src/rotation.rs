//! The 6-D rotation representation of absolute TCP actions (the first two columns of the
//! rotation matrix, continuous where quaternions are not; Zhou et al. 2019) and the policy's
//! `ee_goal` action vector: position, 6-D rotation, gripper, camera pan (11 values).

/// Length of the policy's `ee_goal` action vector.
pub const EE_GOAL_DIM: usize = 11;

/// The first two columns of the rotation matrix of a unit quaternion (w, x, y, z).
pub fn quat_to_6d(q: [f64; 4]) -> [f64; 6] {
    let [w, x, y, z] = q;
    let n = (w * w + x * x + y * y + z * z).sqrt().max(1e-12);
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
        2.0 * (x * y - w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z + w * x),
    ]
}

/// The unit quaternion (w >= 0) of a 6-D rotation, orthonormalised by Gram-Schmidt.
pub fn quat_from_6d(r: [f64; 6]) -> [f64; 4] {
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
    let a = [r[0], r[1], r[2]];
    let na = norm(a);
    let c0 = [a[0] / na, a[1] / na, a[2] / na];
    let b = [r[3], r[4], r[5]];
    let dot = c0[0] * b[0] + c0[1] * b[1] + c0[2] * b[2];
    let b = [b[0] - dot * c0[0], b[1] - dot * c0[1], b[2] - dot * c0[2]];
    let nb = norm(b);
    let c1 = [b[0] / nb, b[1] / nb, b[2] / nb];
    let c2 = [c0[1] * c1[2] - c0[2] * c1[1], c0[2] * c1[0] - c0[0] * c1[2], c0[0] * c1[1] - c0[1] * c1[0]];
    // rotation matrix columns c0, c1, c2 -> quaternion (Shepperd's method)
    let m = [[c0[0], c1[0], c2[0]], [c0[1], c1[1], c2[1]], [c0[2], c1[2], c2[2]]];
    let trace = m[0][0] + m[1][1] + m[2][2];
    let q = if trace > 0.0 {
        let s = (trace + 1.0).sqrt() * 2.0;
        [0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s]
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s]
    };
    if q[0] < 0.0 { q.map(|v| -v) } else { q }
}

/// The Hamilton product `a * b` of quaternions (w, x, y, z).
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// The inverse of a unit quaternion.
pub fn quat_conj(q: [f64; 4]) -> [f64; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// A TCP pose: position and unit quaternion (w, x, y, z), the first 7 proprio values.
pub type TcpPose = [f64; 7];

/// Makes a policy `ee_goal` vector relative to the TCP pose `tcp`: the position becomes an
/// offset in world axes, the rotation one in the TCP frame.
pub fn ee_goal_relative(v: &mut [f64], tcp: &TcpPose) {
    let current = [tcp[3], tcp[4], tcp[5], tcp[6]];
    for d in 0..3 {
        v[d] -= tcp[d];
    }
    let goal = quat_from_6d([v[3], v[4], v[5], v[6], v[7], v[8]]);
    v[3..9].copy_from_slice(&quat_to_6d(quat_mul(quat_conj(current), goal)));
}

/// Undoes [`ee_goal_relative`]: a relative policy `ee_goal` vector back in the world frame.
pub fn ee_goal_absolute(v: &mut [f64], tcp: &TcpPose) {
    let current = [tcp[3], tcp[4], tcp[5], tcp[6]];
    for d in 0..3 {
        v[d] += tcp[d];
    }
    let relative = quat_from_6d([v[3], v[4], v[5], v[6], v[7], v[8]]);
    v[3..9].copy_from_slice(&quat_to_6d(quat_mul(current, relative)));
}

/// The env's flat `ee_goal` action (position, quaternion w x y z, gripper, cam pan: 9 values)
/// as the policy's 11-value vector.
pub fn ee_goal_to_policy(action: &[f64]) -> [f64; EE_GOAL_DIM] {
    let r = quat_to_6d([action[3], action[4], action[5], action[6]]);
    [action[0], action[1], action[2], r[0], r[1], r[2], r[3], r[4], r[5], action[7], action[8]]
}

/// The policy's 11-value `ee_goal` vector as the env's flat 9-value action.
pub fn ee_goal_from_policy(v: &[f64]) -> [f64; 9] {
    let q = quat_from_6d([v[3], v[4], v[5], v[6], v[7], v[8]]);
    [v[0], v[1], v[2], q[0], q[1], q[2], q[3], v[9], v[10]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_d_rotations_round_trip() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.5, 0.5, -0.5, 0.5],
            [0.2, -0.7, 0.4, 0.56],
            [0.0, 0.0, 0.0, 1.0],
        ] {
            let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q = q.map(|v| v / n);
            let back = quat_from_6d(quat_to_6d(q));
            // q and -q are the same rotation
            let dot: f64 = q.iter().zip(&back).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-9, "{q:?} -> {back:?}");
        }
        let action = [0.1, 0.2, 0.3, 0.0, 1.0, 0.0, 0.0, 0.7, -0.5];
        let back = ee_goal_from_policy(&ee_goal_to_policy(&action));
        for (a, b) in action.iter().zip(back) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn relative_goals_round_trip_and_a_goal_at_the_tcp_is_the_identity() {
        let s = 0.5f64.sqrt();
        let tcp: TcpPose = [1.0, -2.0, 0.8, 0.0, s, s, 0.0];
        let goal = ee_goal_to_policy(&[1.3, -1.9, 0.5, 0.2, -0.7, 0.4, 0.56, 1.0, 0.3]);
        let mut v = goal;
        ee_goal_relative(&mut v, &tcp);
        ee_goal_absolute(&mut v, &tcp);
        for (a, b) in goal.iter().zip(v) {
            assert!((a - b).abs() < 1e-9, "{goal:?} -> {v:?}");
        }
        let mut at_tcp = ee_goal_to_policy(&[1.0, -2.0, 0.8, 0.0, s, s, 0.0, 0.0, 0.0]);
        ee_goal_relative(&mut at_tcp, &tcp);
        let identity = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        for (a, b) in at_tcp[..9].iter().zip(identity) {
            assert!((a - b).abs() < 1e-9, "{at_tcp:?}");
        }
    }
}
