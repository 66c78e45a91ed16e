//! The observation is computed from joint measurements by forward kinematics
//! (what a ROS node sees). It must agree with where the physics actually put
//! the bodies, or a policy trained here would see a different robot.

use ftc_core::env::DrawerEnv;
use rand::{Rng, SeedableRng};

#[test]
fn kinematic_frames_match_the_simulated_bodies() {
    let mut env = DrawerEnv::shipped().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    env.reset(4);
    for step in 0..200 {
        let a: [f32; 9] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        env.step_action(&a);
        let f = env.frames();
        let hand = env.scene().hand_pose();
        let (l, r) = env.scene().finger_poses();
        let d_hand = (f.hand.translation.vector - hand.translation.vector).norm();
        let d_rot = f.hand.rotation.angle_to(&hand.rotation);
        let d_l = (f.left_finger - l.translation.vector).norm();
        let d_r = (f.right_finger - r.translation.vector).norm();
        let d_drawer =
            (f.drawer.translation.vector - env.scene().drawer_pose().translation.vector).norm();
        assert!(d_hand < 1e-4 && d_rot < 1e-4 && d_l < 1e-4 && d_r < 1e-4 && d_drawer < 1e-4,
            "step {step}: hand {d_hand} m / {d_rot} rad, fingers {d_l} {d_r} m, drawer {d_drawer} m");
    }
}
