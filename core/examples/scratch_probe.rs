use ftc_core::env::DrawerEnv;
fn main() {
    let mut env = DrawerEnv::shipped().unwrap();
    env.reset(0);
    let t0 = std::time::Instant::now();
    let f = env.frames();
    println!("start q {:?}", env.state().position);
    println!("robot grasp {:?} drawer grasp {:?}", f.robot_grasp, f.drawer_grasp);
    println!("hand z axis {:?} y axis {:?}", f.hand.rotation * nalgebra::Vector3::z(), f.hand.rotation * nalgebra::Vector3::y());
    let a = [0f32; 9];
    for k in 0..120 {
        let r = env.step_action(&a);
        if k % 30 == 0 { println!("step {k} q {:?} reward {:.3}", env.state().position.map(|x| (x*1000.0).round()/1000.0), r.reward.total); }
    }
    println!("after 2s q {:?}", env.state().position.map(|x| (x*1000.0).round()/1000.0));
    println!("targets  {:?}", env.targets().map(|x| (x*1000.0).round()/1000.0));
    println!("effort {:?}", env.state().effort.map(|x| (x*10.0).round()/10.0));
    println!("elapsed {:?} for 120 steps", t0.elapsed());
}
