//! Reading a shear-cell time series (`timeseries.csv` of `granflow dem run`, or any CSV with
//! a header row after optional `#` lines) back in, and block means along it, for `granflow dem plot`.

use std::path::{Path, PathBuf};

/// Why a time series could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: no header row")]
    Empty { path: PathBuf },
    #[error("{path}: line {line}: {found} fields, the header has {expected}")]
    Width {
        path: PathBuf,
        line: usize,
        found: usize,
        expected: usize,
    },
    #[error("{path}: line {line}, column `{column}`: `{text}` is not a number")]
    Number {
        path: PathBuf,
        line: usize,
        column: String,
        text: String,
    },
    #[error("{path}: no column `{column}` (columns: {available})")]
    Column {
        path: PathBuf,
        column: String,
        available: String,
    },
}

/// Columns of numbers under named headers.
#[derive(Clone, Debug)]
pub struct TimeSeries {
    pub path: PathBuf,
    pub names: Vec<String>,
    /// `columns[j][i]`: row i of column j.
    pub columns: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// Parse comma-separated text whose first line names the columns, after any `#` lines
    /// (the provenance that `granflow dem run` writes first).
    pub fn parse(path: &Path, text: &str) -> Result<Self, SeriesError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !(l.trim().is_empty() || l.starts_with('#')));
        let (_, header) = lines.next().ok_or_else(|| SeriesError::Empty {
            path: path.to_owned(),
        })?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_owned()).collect();
        let mut columns = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                return Err(SeriesError::Width {
                    path: path.to_owned(),
                    line: i + 1,
                    found: fields.len(),
                    expected: names.len(),
                });
            }
            for ((col, name), f) in columns.iter_mut().zip(&names).zip(fields) {
                col.push(f.trim().parse().map_err(|_| SeriesError::Number {
                    path: path.to_owned(),
                    line: i + 1,
                    column: name.clone(),
                    text: f.trim().to_owned(),
                })?);
            }
        }
        Ok(Self {
            path: path.to_owned(),
            names,
            columns,
        })
    }

    /// Read a CSV file, or `DIR/timeseries.csv` when given a run directory.
    pub fn read(path: &Path) -> Result<Self, SeriesError> {
        let file = if path.is_dir() {
            path.join("timeseries.csv")
        } else {
            path.to_owned()
        };
        let text = std::fs::read_to_string(&file).map_err(|e| SeriesError::Io {
            path: file.clone(),
            message: e.to_string(),
        })?;
        Self::parse(&file, &text)
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Result<&[f64], SeriesError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|j| self.columns[j].as_slice())
            .ok_or_else(|| SeriesError::Column {
                path: self.path.clone(),
                column: name.to_owned(),
                available: self.names.join(", "),
            })
    }
}

/// Means of `y` over consecutive bins of `x` of the given width (by the x value, unlike
/// [`super::average::block_means`], which splits a series into equal-count blocks), starting at the bin that holds
/// the first sample: (bin centre, mean) for every bin with samples. A width of zero (or less)
/// returns the samples unchanged. Samples are assumed in increasing `x`, as a time series is.
pub fn binned_means(x: &[f64], y: &[f64], width: f64) -> (Vec<f64>, Vec<f64>) {
    if width <= 0.0 || x.is_empty() {
        return (x.to_vec(), y.to_vec());
    }
    let origin = (x[0] / width).floor() * width;
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let (mut bin, mut sum, mut n) = (None::<i64>, 0.0, 0usize);
    for (&xi, &yi) in x.iter().zip(y) {
        let b = ((xi - origin) / width).floor() as i64;
        if bin != Some(b) {
            if let Some(prev) = bin {
                xs.push(origin + (prev as f64 + 0.5) * width);
                ys.push(sum / n as f64);
            }
            (bin, sum, n) = (Some(b), 0.0, 0);
        }
        sum += yi;
        n += 1;
    }
    if let Some(prev) = bin {
        xs.push(origin + (prev as f64 + 0.5) * width);
        ys.push(sum / n as f64);
    }
    (xs, ys)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_columns_and_names_bad_fields() {
        let p = Path::new("ts.csv");
        let ts = TimeSeries::parse(p, "# granflow\nstrain,theta\n0.5,1\n1.5,2\n").unwrap();
        assert_eq!(ts.column("theta").unwrap(), &[1.0, 2.0]);
        let e = ts.column("p").unwrap_err().to_string();
        assert!(e.contains("ts.csv") && e.contains("`p`") && e.contains("strain, theta"));
        let e = TimeSeries::parse(p, "strain,theta\n0.5\n").unwrap_err();
        assert!(
            e.to_string().contains("line 2: 1 fields, the header has 2"),
            "{e}"
        );
        let e = TimeSeries::parse(p, "strain,theta\n0.5,x\n").unwrap_err();
        assert!(e.to_string().contains("column `theta`: `x`"), "{e}");
    }

    #[test]
    fn binned_means_average_each_bin() {
        // Bins of width 1 from x = 0: {0.25, 0.75} → 2, {1.25} → 5, {3.5} → 7 (bin 2 empty).
        let (x, y) = binned_means(&[0.25, 0.75, 1.25, 3.5], &[1.0, 3.0, 5.0, 7.0], 1.0);
        assert_eq!(x, vec![0.5, 1.5, 3.5]);
        assert_eq!(y, vec![2.0, 5.0, 7.0]);
        let (x, y) = binned_means(&[0.25, 0.75], &[1.0, 3.0], 0.0);
        assert_eq!((x, y), (vec![0.25, 0.75], vec![1.0, 3.0]));
    }
}
