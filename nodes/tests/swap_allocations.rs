//! Installing a prepared policy on the control thread allocates nothing:
//! taking it from the worker, the pointer move into the controller, and
//! handing the old one back to the worker (which frees it there). The
//! load, checks and warm-up happen on the worker thread. The very first
//! take of the process makes one allocation (a lazy one-time
//! initialisation); every one after it none, which is what is asserted.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ftc_core::config::TaskConfig;
use ftc_core::controller::IkBaselineConfig;
use ftc_nodes::control::{swap::load_policy, SwapWorker, Switchable};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static A: counting_alloc::Counting = counting_alloc::Counting;

#[test]
fn taking_and_installing_a_prepared_policy_neither_allocates_nor_frees_on_the_control_thread() {
    let task_file = ftc_core::assets::asset("task.yaml");
    let task = Arc::new(TaskConfig::from_file(&task_file).unwrap());
    let version = ftc_policy::task_version_of_file(&task_file).unwrap();
    let file = ftc_core::assets::assets_dir().join("../policies/default.onnx");
    let first = load_policy(&file, &task, &version).unwrap();
    let ik = IkBaselineConfig::shipped().unwrap();
    let mut controller = Switchable::new(Box::new(first), &task, &ik).unwrap();
    let worker = SwapWorker::<u32>::spawn(Arc::clone(&task), version).unwrap();

    for round in 0..4 {
        worker
            .request(round, file.display().to_string())
            .map_err(|e| e.1)
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        // Counted from the polling on: what the control loop does each tick.
        counting_alloc::start();
        let prepared = loop {
            if let Some(p) = worker.try_take() {
                break p;
            }
            assert!(Instant::now() < deadline, "no policy from the worker");
            std::thread::sleep(Duration::from_millis(1));
        };
        let new = prepared.controller.expect("the shipped policy loads");
        let old = controller.replace_policy(new);
        worker.retire(old);
        let counted = counting_alloc::stop();
        if round > 0 {
            assert_eq!(counted, (0, 0), "allocations, frees in round {round}");
        }
        drop((prepared.response, prepared.active));
    }
}
