//! Pointer helpers shared by the FMI 2 and FMI 3 shells: null checks and slices from C arrays,
//! each returning a [`ShellError`] instead of dereferencing garbage.

use super::instance::ShellError;
use std::ffi::{CStr, c_char};

/// `n` elements at `ptr` as a slice; `n == 0` accepts NULL.
///
/// # Safety
/// When `n > 0` and `ptr` is non-null, `ptr` must point to `n` initialised `T`s that stay valid
/// and unaliased by writers for `'a` (the FMI caller's contract for array arguments).
pub unsafe fn slice<'a, T>(
    func: &'static str,
    arg: &'static str,
    ptr: *const T,
    n: usize,
) -> Result<&'a [T], ShellError> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(ShellError::Null { func, arg });
    }
    // SAFETY: non-null and, per the caller's contract, valid for `n` reads.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// `n` writable elements at `ptr`; `n == 0` accepts NULL.
///
/// # Safety
/// When `n > 0` and `ptr` is non-null, `ptr` must point to `n` writable `T`s valid for `'a` and
/// not otherwise accessed meanwhile.
pub unsafe fn slice_mut<'a, T>(
    func: &'static str,
    arg: &'static str,
    ptr: *mut T,
    n: usize,
) -> Result<&'a mut [T], ShellError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(ShellError::Null { func, arg });
    }
    // SAFETY: non-null and, per the caller's contract, valid for `n` writes.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// A NUL-terminated C string as UTF-8.
///
/// # Safety
/// A non-null `ptr` must point to a NUL-terminated string valid for the call.
pub unsafe fn string(
    func: &'static str,
    arg: &'static str,
    ptr: *const c_char,
) -> Result<String, ShellError> {
    if ptr.is_null() {
        return Err(ShellError::Null { func, arg });
    }
    // SAFETY: non-null and NUL-terminated per the caller's contract.
    let s = unsafe { CStr::from_ptr(ptr) };
    s.to_str()
        .map(str::to_owned)
        .map_err(|_| ShellError::Invalid {
            func,
            what: format!("argument `{arg}` is not UTF-8"),
        })
}

/// Escapes `%` so printf-style loggers print the message verbatim, and drops NULs.
pub fn log_text(msg: &str) -> std::ffi::CString {
    let escaped = msg.replace('%', "%%").replace('\0', " ");
    std::ffi::CString::new(escaped).unwrap_or_default()
}

/// Most bytes an OSMP-style pointer input may describe (256 MiB).
pub const MAX_OSMP_BYTES: usize = 1 << 28;

/// The bytes an ASAM OSMP-style pointer input describes: address `hi << 32 | lo` (each an
/// FMI Integer holding 32 bits), `size` bytes. `size == 0` means "nothing" (empty slice).
///
/// The FMU cannot check the address: the OSMP convention makes the master responsible for
/// passing a buffer of `size` bytes that stays valid and unchanged until `fmi2DoStep` returns.
///
/// # Safety
/// When `size > 0`, the address must point to `size` readable bytes valid for `'a`.
pub unsafe fn osmp_bytes<'a>(lo: i32, hi: i32, size: i32) -> Result<&'a [u8], String> {
    if size == 0 {
        return Ok(&[]);
    }
    let n = usize::try_from(size).map_err(|_| format!("camera.size is negative ({size})"))?;
    if n > MAX_OSMP_BYTES {
        return Err(format!("camera.size {n} exceeds {MAX_OSMP_BYTES} bytes"));
    }
    let addr = (u64::from(hi as u32) << 32) | u64::from(lo as u32);
    if addr == 0 {
        return Err("camera.size is set but camera.base.lo/hi is a NULL address".into());
    }
    let ptr = addr as usize as *const u8;
    // SAFETY: OSMP contract (above): the master owns `size` readable bytes at this address for
    // the duration of the step; it is non-null and `n` is bounded.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// What an `fmi2FMUstate` / `fmi3FMUState` points to: a snapshot of one instance, tagged so
/// that a foreign or freed pointer is refused rather than read.
pub struct FmuState {
    magic: u64,
    /// The instance snapshot ([`super::instance::Instance::snapshot`]).
    pub bytes: Vec<u8>,
}

/// The state behind `p`, if it is one of ours (tag `magic`).
///
/// # Safety
/// `p` must be NULL or a pointer this FMU handed out through [`put_state`] and not yet freed.
pub unsafe fn state_mut<'a>(
    func: &'static str,
    p: *mut std::ffi::c_void,
    magic: u64,
) -> Result<&'a mut FmuState, ShellError> {
    let s = p as *mut FmuState;
    // SAFETY: non-null pointers are live `FmuState`s per the contract; the tag is checked.
    if s.is_null() || unsafe { (*s).magic } != magic {
        return Err(ShellError::Invalid {
            func,
            what: "not an FMU state of this FMU".into(),
        });
    }
    // SAFETY: checked above.
    Ok(unsafe { &mut *s })
}

/// Stores `bytes` in `*slot`: into the state already there when it is ours, else a new one.
///
/// # Safety
/// `slot` must be NULL or writable; `*slot` NULL or a state handed out by this FMU.
pub unsafe fn put_state(
    func: &'static str,
    slot: *mut *mut std::ffi::c_void,
    magic: u64,
    bytes: Vec<u8>,
) -> Result<(), ShellError> {
    if slot.is_null() {
        return Err(ShellError::Null {
            func,
            arg: "FMUstate",
        });
    }
    // SAFETY: `slot` is writable and `*slot` is NULL or ours, per the contract.
    unsafe {
        match state_mut(func, *slot, magic) {
            Ok(s) => s.bytes = bytes,
            Err(_) => *slot = Box::into_raw(Box::new(FmuState { magic, bytes })) as *mut _,
        }
    }
    Ok(())
}

/// Frees `*slot` (NULL is fine) and sets it to NULL.
///
/// # Safety
/// As for [`put_state`].
pub unsafe fn free_state(
    func: &'static str,
    slot: *mut *mut std::ffi::c_void,
    magic: u64,
) -> Result<(), ShellError> {
    // SAFETY: per the contract.
    unsafe {
        if slot.is_null() || (*slot).is_null() {
            return Ok(());
        }
        state_mut(func, *slot, magic)?;
        drop(Box::from_raw(*slot as *mut FmuState));
        *slot = std::ptr::null_mut();
    }
    Ok(())
}

/// Copies the state's bytes into `buf`, which must be exactly as large.
///
/// # Safety
/// `state` as for [`state_mut`]; `buf` writable for `size` bytes.
pub unsafe fn copy_state_out(
    func: &'static str,
    state: *mut std::ffi::c_void,
    magic: u64,
    buf: *mut u8,
    size: usize,
) -> Result<(), ShellError> {
    // SAFETY: per the contract.
    let s = unsafe { state_mut(func, state, magic)? };
    if size != s.bytes.len() {
        return Err(ShellError::Size {
            func,
            what: format!("buffer is {size} bytes, the state needs {}", s.bytes.len()),
        });
    }
    // SAFETY: per the contract.
    unsafe { slice_mut(func, "serializedState", buf, size)? }.copy_from_slice(&s.bytes);
    Ok(())
}

/// Writes the state's size to `size`.
///
/// # Safety
/// `state` as for [`state_mut`]; `size` NULL or writable.
pub unsafe fn state_size(
    func: &'static str,
    state: *mut std::ffi::c_void,
    magic: u64,
    size: *mut usize,
) -> Result<(), ShellError> {
    // SAFETY: per the contract.
    let s = unsafe { state_mut(func, state, magic)? };
    if size.is_null() {
        return Err(ShellError::Null { func, arg: "size" });
    }
    // SAFETY: non-null and writable per the contract.
    unsafe { *size = s.bytes.len() };
    Ok(())
}
