//! The C functions of MuJoCo 2.2.2 (`mujoco.h`), loaded from `libmujoco.so` at run time so
//! that builds and users without MuJoCo are unaffected until they simulate.

use std::ffi::{CStr, c_char, c_int, c_void};
use std::sync::{Mutex, OnceLock};

use super::layout::{MjData, MjModel};
use crate::PhysicsError;

type LoadXmlFn =
    unsafe extern "C" fn(*const c_char, *const c_void, *mut c_char, c_int) -> *mut MjModel;
type DeleteModelFn = unsafe extern "C" fn(*mut MjModel);
type MakeDataFn = unsafe extern "C" fn(*const MjModel) -> *mut MjData;
type DeleteDataFn = unsafe extern "C" fn(*mut MjData);
type ModelDataFn = unsafe extern "C" fn(*const MjModel, *mut MjData);
type Name2IdFn = unsafe extern "C" fn(*const MjModel, c_int, *const c_char) -> c_int;
type FullMFn = unsafe extern "C" fn(*const MjModel, *mut f64, *const f64);
type RneFn = unsafe extern "C" fn(*const MjModel, *mut MjData, c_int, *mut f64);
type ContactForceFn = unsafe extern "C" fn(*const MjModel, *const MjData, c_int, *mut f64);
type VersionFn = unsafe extern "C" fn() -> c_int;
/// `mju_user_error` / `mju_user_warning`: global handler pointers in the library.
type HandlerFn = unsafe extern "C" fn(*const c_char);

/// The MuJoCo version these bindings mirror (`mj_version()` = 222).
pub const VERSION: c_int = 222;

pub struct Api {
    _library: libloading::Library,
    pub load_xml: LoadXmlFn,
    pub delete_model: DeleteModelFn,
    pub make_data: MakeDataFn,
    pub delete_data: DeleteDataFn,
    pub reset_data: ModelDataFn,
    pub step: ModelDataFn,
    pub forward: ModelDataFn,
    pub name2id: Name2IdFn,
    pub full_m: FullMFn,
    pub rne: RneFn,
    pub contact_force: ContactForceFn,
}

// SAFETY: plain function pointers into a library that is never unloaded; each Model/Data
// pair is used from one thread at a time (`Simulation` is Send, not Sync), and loading,
// which touches MuJoCo's global XML state, is serialised by `LOAD_LOCK`.
unsafe impl Send for Api {}
unsafe impl Sync for Api {}

/// `mj_loadXML` keeps global parser state: one load at a time per process.
pub static LOAD_LOCK: Mutex<()> = Mutex::new(());

/// Library names tried in order (Debian's `libmujoco2.2.2` ships the versioned name,
/// `libmujoco-dev` the link).
const LIBRARY_NAMES: &[&str] = &["libmujoco.so.2.2.2", "libmujoco.so"];
const PACKAGE: &str = "libmujoco-dev";
const ENV_OVERRIDE: &str = "BRACE_MUJOCO_LIB";

/// Loads MuJoCo once per process; later calls return the same result.
pub fn api() -> Result<&'static Api, PhysicsError> {
    static API: OnceLock<Result<Api, PhysicsError>> = OnceLock::new();
    API.get_or_init(load).as_ref().map_err(Clone::clone)
}

/// The first of `$BRACE_MUJOCO_LIB` and `names` that loads.
fn open(names: &[&str]) -> Result<libloading::Library, PhysicsError> {
    let mut tried = Vec::new();
    let candidates = std::env::var(ENV_OVERRIDE)
        .into_iter()
        .chain(names.iter().map(|s| s.to_string()));
    for name in candidates {
        // SAFETY: loading runs the library's initialisers, which have no preconditions.
        match unsafe { libloading::Library::new(&name) } {
            Ok(lib) => return Ok(lib),
            Err(e) => tried.push(format!("{name} ({e})")),
        }
    }
    Err(PhysicsError::Unavailable(format!(
        "MuJoCo is not installed: could not load {}. Install the Debian package `{PACKAGE}` \
         (apt-get install {PACKAGE}) or set {ENV_OVERRIDE} to the library's path.",
        tried.join(", ")
    )))
}

fn load() -> Result<Api, PhysicsError> {
    let library = open(LIBRARY_NAMES)?;
    let missing = |e: libloading::Error| {
        PhysicsError::Unavailable(format!("the loaded MuJoCo library lacks a symbol: {e}"))
    };
    // SAFETY: the symbol types match mujoco.h of MuJoCo 2.2.2; the version is checked
    // before anything else is called.
    unsafe {
        let version = *library.get::<VersionFn>(b"mj_version\0").map_err(missing)?;
        let found = version();
        if found != VERSION {
            return Err(PhysicsError::Unavailable(format!(
                "brace mirrors the structs of MuJoCo 2.2.2 (`{PACKAGE}`), but the library \
                 loaded is version {}.{}.{}",
                found / 100,
                found / 10 % 10,
                found % 10
            )));
        }
        // MuJoCo's default error handler exits the process; ours says why and exits with
        // brace's internal-error code. Warnings are counted in mjData.warning, which
        // `Simulation::step` checks, so their printing is silenced.
        let error = *library
            .get::<*mut Option<HandlerFn>>(b"mju_user_error\0")
            .map_err(missing)?;
        *error = Some(on_error);
        let warning = *library
            .get::<*mut Option<HandlerFn>>(b"mju_user_warning\0")
            .map_err(missing)?;
        *warning = Some(on_warning);
        Ok(Api {
            load_xml: *library.get(b"mj_loadXML\0").map_err(missing)?,
            delete_model: *library.get(b"mj_deleteModel\0").map_err(missing)?,
            make_data: *library.get(b"mj_makeData\0").map_err(missing)?,
            delete_data: *library.get(b"mj_deleteData\0").map_err(missing)?,
            reset_data: *library.get(b"mj_resetData\0").map_err(missing)?,
            step: *library.get(b"mj_step\0").map_err(missing)?,
            forward: *library.get(b"mj_forward\0").map_err(missing)?,
            name2id: *library.get(b"mj_name2id\0").map_err(missing)?,
            full_m: *library.get(b"mj_fullM\0").map_err(missing)?,
            rne: *library.get(b"mj_rne\0").map_err(missing)?,
            contact_force: *library.get(b"mj_contactForce\0").map_err(missing)?,
            _library: library,
        })
    }
}

/// `mju_error` in 2.2.2 continues after the handler returns (e.g. past a stack overflow),
/// so returning would be undefined behaviour: the process ends, as MuJoCo's own handler
/// does, but with the message and exit code 3 (brace's internal error).
unsafe extern "C" fn on_error(message: *const c_char) {
    // SAFETY: MuJoCo passes a NUL-terminated message.
    let text = unsafe { CStr::from_ptr(message) }.to_string_lossy();
    eprintln!("internal error: MuJoCo: {text}");
    std::process::exit(3);
}

unsafe extern "C" fn on_warning(_message: *const c_char) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_names_the_package() {
        let Err(PhysicsError::Unavailable(message)) = open(&["libno_such_mujoco_xyz.so"]) else {
            if std::env::var(ENV_OVERRIDE).is_ok() {
                return; // the override loaded
            }
            panic!("a library that does not exist loaded");
        };
        assert!(
            message.contains("apt-get install libmujoco-dev"),
            "{message}"
        );
        assert!(message.contains("libno_such_mujoco_xyz.so"), "{message}");
    }
}
