//! Master unit tests: model-description reading (on the shell's own XML for the test model),
//! archive safety, system-file errors.

use super::MasterError;
use super::archive::unpack;
use super::description::{VarType, Version, parse};
use crate::fmu::model::{Model, instantiation_token};
use crate::fmu::model_description::{XmlOptions, model_description};
use crate::fmu::ports::FmiVersion;
use crate::fmu::tests::Gain;
use std::io::Write;

fn xml(version: FmiVersion) -> String {
    let ports = Gain::ports(version, &3).unwrap();
    let opts = XmlOptions {
        model_name: "gain".into(),
        model_identifier: "gain".into(),
        token: instantiation_token::<Gain>(version, &3).unwrap(),
        description: String::new(),
        generation_tool: "test".into(),
        default_step_s: 0.1,
        default_stop_s: 1.0,
    };
    model_description(&ports, &opts)
}

#[test]
fn reads_what_the_shell_writes_for_both_versions() {
    let md2 = parse(&xml(FmiVersion::Fmi2)).unwrap();
    assert_eq!(md2.version, Version::V2);
    assert_eq!(md2.model_identifier, "gain");
    let n = md2.variable("n").unwrap();
    assert_eq!(
        (n.ty, n.causality.as_str(), n.len),
        (VarType::Integer, "output", 1)
    );
    assert_eq!(md2.default_step_s, Some(0.1));
    let md3 = parse(&xml(FmiVersion::Fmi3)).unwrap();
    assert_eq!(md3.version, Version::V3);
    assert_eq!(md3.variable("s").unwrap().len, 3);
    assert_eq!(md3.variable("b").unwrap().ty, VarType::Binary);
    assert_eq!(md3.variable("time").unwrap().causality, "independent");
}

#[test]
fn refuses_model_exchange_only_and_unknown_versions() {
    let me = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g"><ModelExchange modelIdentifier="m"/><ModelVariables/></fmiModelDescription>"#;
    let e = parse(me).unwrap_err();
    assert!(e.to_string().contains("not a co-simulation FMU"), "{e}");
    let v1 = r#"<fmiModelDescription fmiVersion="1.0" modelName="m" guid="g"/>"#;
    assert!(parse(v1).unwrap_err().to_string().contains("1.0"));
    assert!(matches!(parse("<oops"), Err(MasterError::Description(_))));
}

#[test]
fn archive_entries_may_not_escape_the_directory() {
    let dir = std::env::temp_dir().join(format!("agrinav-master-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("evil.fmu");
    let mut zw = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    zw.start_file("../evil.txt", zip::write::SimpleFileOptions::default())
        .unwrap();
    zw.write_all(b"x").unwrap();
    zw.finish().unwrap();
    let e = unpack(&path).unwrap_err();
    assert!(e.to_string().contains("not a plain relative path"), "{e}");
    assert!(!dir.parent().unwrap().join("evil.txt").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn system_file_errors_name_the_problem() {
    let file: super::SystemFile = toml::from_str("step_s = 0.0\nstop_s = 1.0\nfmu = []\n").unwrap();
    let e = super::System::load(file, std::path::Path::new("."))
        .err()
        .unwrap();
    assert!(e.to_string().contains("step_s must be > 0"), "{e}");
    let file: super::SystemFile = toml::from_str(
        "step_s = 0.1\nstop_s = 1.0\n[[fmu]]\nname = \"a\"\npath = \"/nonexistent.fmu\"\n",
    )
    .unwrap();
    let e = super::System::load(file, std::path::Path::new("."))
        .err()
        .unwrap();
    assert!(e.to_string().contains("/nonexistent.fmu"), "{e}");
    assert!(
        toml::from_str::<super::SystemFile>("step_s = 0.1\nstop_s = 1.0\nfmu = []\nbogus = 1\n")
            .is_err()
    );
}

#[test]
fn coupling_parses_and_system_files_round_trip() {
    let text = "step_s = 0.1\nstop_s = 1.0\ncoupling = \"gauss-seidel\"\n[[fmu]]\nname = \"c\"\npath = \"c.fmu\"\n[fmu.start]\n\"config.toml\" = \"\"\"\n[a]\nb = 1\n\"\"\"\n[[connection]]\nfrom = \"p.*\"\nto = \"c.*\"\n";
    let file: super::SystemFile = toml::from_str(text).unwrap();
    assert_eq!(file.coupling, super::Coupling::GaussSeidel);
    // What `agrinav sim --fmu` writes reads back the same.
    let again: super::SystemFile = toml::from_str(&toml::to_string(&file).unwrap()).unwrap();
    assert_eq!(again.coupling, file.coupling);
    assert_eq!(again.fmu[0].start, file.fmu[0].start);
    assert_eq!(again.connection[0].to, "c.*");
    let default: super::SystemFile =
        toml::from_str("step_s = 0.1\nstop_s = 1.0\nfmu = []\n").unwrap();
    assert_eq!(default.coupling, super::Coupling::Jacobi);
    let e = toml::from_str::<super::SystemFile>(
        "step_s = 0.1\nstop_s = 1.0\nfmu = []\ncoupling = \"seidel\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("gauss-seidel"), "{e}");
}
