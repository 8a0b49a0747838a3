//! The files `export` and `recover` write: never over their input, never over an existing file
//! unless `--overwrite`, and whole or not at all. The data goes to a temporary file next to the
//! destination, renamed onto it only when the command has a result; a command that fails (a
//! typo in the topic, nothing readable) leaves the destination as it was.

use anyhow::Context;
use std::fs::File;
use std::path::{Path, PathBuf};

/// An output file being written: [`Output::commit`] puts it in place; dropped without a commit,
/// nothing is left behind.
pub struct Output {
    dest: PathBuf,
    overwrite: bool,
    tmp: tempfile::NamedTempFile,
}

impl Output {
    /// Start writing `dest`, refused before any work if it is `input` (also through another
    /// name: a hard link, `./`), or exists and `overwrite` is not given.
    pub fn begin(dest: &Path, input: &Path, overwrite: bool) -> anyhow::Result<Self> {
        if crate::record::same_file(dest, input) {
            anyhow::bail!(
                "{}: refusing to write over the input file {} (give another output file)",
                dest.display(),
                input.display()
            );
        }
        if dest.is_dir() {
            anyhow::bail!("{}: is a directory (expected a file name)", dest.display());
        }
        if !overwrite && dest.symlink_metadata().is_ok() {
            anyhow::bail!(
                "{}: already exists; give --overwrite to replace it, or another file name",
                dest.display()
            );
        }
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut b = tempfile::Builder::new();
        b.prefix(".swinglab-").suffix(".part");
        // the file's mode as `File::create` gives it (0666 less the umask), not the
        // temporary file's private 0600
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = b
            .tempfile_in(dir)
            .with_context(|| format!("cannot create {}", dest.display()))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            overwrite,
            tmp,
        })
    }

    /// The temporary file's path (for writers that open a path themselves).
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// The temporary file, open for writing.
    pub fn file(&mut self) -> &mut File {
        self.tmp.as_file_mut()
    }

    /// Put the finished file in place: renamed onto the destination (which, without
    /// `--overwrite`, must still not exist: another program may have made it meanwhile).
    pub fn commit(self) -> anyhow::Result<()> {
        let dest = self.dest;
        let kept = if self.overwrite {
            self.tmp.persist(&dest).map(|_| ())
        } else {
            self.tmp.persist_noclobber(&dest).map(|_| ())
        };
        kept.map_err(|e| {
            if e.error.kind() == std::io::ErrorKind::AlreadyExists {
                anyhow::anyhow!(
                    "{}: was created by another program while this one wrote it; not replaced \
                     (give --overwrite to replace it)",
                    dest.display()
                )
            } else {
                anyhow::anyhow!("cannot write {}: {}", dest.display(), e.error)
            }
        })
    }
}
