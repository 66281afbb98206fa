//! How topvnav touches the file system, in one place, so that no file a user names and no
//! file a run folder holds can make the program take unbounded memory or write somewhere it
//! should not.
//!
//! * **Reading** ([`read`], [`read_text`], [`read_own`], [`open`]): every file is read
//!   through a size cap that depends on what kind of file it is ([`Kind`], listed in
//!   docs/config.md), and only if it is a regular file: a device (`/dev/zero`), a FIFO or a
//!   folder is refused with an error naming it, before a byte is read. What a decompressor
//!   yields is counted too ([`Inflating`]), against the kind's inflated cap. Files a run
//!   folder holds (records, cached replies, trajectories) are read with [`read_own`], which
//!   also refuses a symbolic link where the program's own file should be.
//! * **Walking** ([`walk`]): the files under a folder a user named, without following a
//!   link, naming what was passed over.
//! * **Writing** ([`write_atomic`], [`open_append`], [`create_new_file`], [`create_dir`]):
//!   whole files go to a temporary file beside the target and are renamed over it, so a
//!   reader never sees half a file and a link planted where a result should be is never
//!   written through; only a regular file is ever replaced ([`refuse_replacing`]: a device
//!   or FIFO at the target is an error); files that grow (`episodes.jsonl`) and files
//!   written as a stream (an animation) are opened refusing a link; folders inside a run
//!   folder are created refusing a link among their parts; an output is never one of the
//!   command's inputs ([`refuse_input`]).
//!
//! A symbolic link found where the program's own file should be is an error naming it,
//! never followed.

mod error;
mod kind;
mod read;
mod same;
mod walk;
mod write;

pub use error::FileError;
pub use kind::{markdown_table, Kind};
pub use read::{file_error_of, into_file_error, open, read, read_own, read_own_text, read_text, Inflating};
pub use same::refuse_input;
pub use walk::{walk, Walk, MAX_WALK_DEPTH, MAX_WALK_ENTRIES};
pub use write::{
    create_dir, create_new_file, create_root, open_append, refuse_replacing, refuse_symlink, write_atomic, Streamed,
};

#[cfg(all(test, unix))]
mod tests;
