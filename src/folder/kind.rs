//! What a path is when it is not the regular file idmp reads: [`BadFile`].

/// A path that is not a regular file, or too large to read: what it is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadFile(pub String);

pub(super) fn bad_file(reason: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, BadFile(reason))
}

/// True when `error` is a [`BadFile`] (not a regular file, too large).
pub fn is_bad_file(error: &std::io::Error) -> bool {
    error.get_ref().is_some_and(|e| e.is::<BadFile>())
}

/// What kind of file `meta` describes, for messages ("a FIFO").
pub fn kind_name(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}
