"""Each kind of bad input gives exit code 2 and one line naming the file, column and value."""

from __future__ import annotations

from pathlib import Path

from decentral.cli import main

NEURONS = "bodyId,type,class,outputRois\n1,IN03A001,intrinsic neuron,LegNpT1_L\n2,Ti flexor MN,motor neuron,LegNpT1_L\n3,IN13A002,intrinsic neuron,LegNpT1_L\n"
EDGES = "bodyId_pre,bodyId_post,weight\n1,2,10\n3,2,7\n3,1,6\n"


def make(tmp_path: Path, neurons: str = NEURONS, edges: str | None = EDGES, **extra: str) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "neurons.csv").write_text(neurons)
    if edges is not None:
        (tmp_path / "connections.csv").write_text(edges)
    for name, text in extra.items():
        (tmp_path / (name.replace("_", "-") + ".csv")).write_text(text)
    return tmp_path


def run_error(capsys, *argv: str) -> str:
    rc = main(["connectome", "summary", *argv])
    captured = capsys.readouterr()
    assert rc == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("decentral connectome: error: ")
    return lines[0]


def test_joint_without_motor_pool_is_an_empty_selection(tmp_path, capsys):
    # The baseline the cases below differ from loads fine, but its leg has knee motor neurons only.
    source = make(tmp_path)
    message = run_error(capsys, "--source", str(source))
    assert "no hip motor neurons" in message and "LegNpT1_L" in message


def test_missing_directory(tmp_path, capsys):
    message = run_error(capsys, "--source", str(tmp_path / "nope"))
    assert "nope: no such file or directory" in message


def test_missing_connection_file(tmp_path, capsys):
    message = run_error(capsys, "--source", str(make(tmp_path, edges=None)))
    assert "no edges table" in message and "connections.csv" in message


def test_missing_neuron_file(tmp_path, capsys):
    (tmp_path / "connections.csv").write_text(EDGES)
    message = run_error(capsys, "--source", str(tmp_path))
    assert "no neurons table" in message and "neurons.csv" in message


def test_missing_column(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,synapse\n1,2,10\n")
    message = run_error(capsys, "--source", str(source))
    assert "connections.csv: missing column 'weight'" in message and "have: bodyId_pre, bodyId_post, synapse" in message


def test_non_numeric_weight(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\n1,2,10\n3,2,many\n")
    message = run_error(capsys, "--source", str(source))
    assert "connections.csv: column 'weight', line 3: 'many' is not a number" in message


def test_empty_weight(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\n1,2,10\n3,2,\n")
    message = run_error(capsys, "--source", str(source))
    assert "column 'weight', line 3" in message and "is empty" in message


def test_negative_weight(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\n1,2,10\n3,2,-4\n")
    message = run_error(capsys, "--source", str(source))
    assert "connections.csv: column 'weight', line 3: " in message and "-4" in message and "negative" in message


def test_unknown_body_id(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\n1,2,10\n3,99,7\n")
    message = run_error(capsys, "--source", str(source))
    assert "connections.csv: column 'bodyId_post', line 3: bodyId 99 is not in neurons.csv" in message


def test_non_integer_body_id(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\nabc,2,10\n")
    message = run_error(capsys, "--source", str(source))
    assert "column 'bodyId_pre', line 2: 'abc' is not an integer bodyId" in message


def test_duplicate_edges(tmp_path, capsys):
    source = make(tmp_path, edges="bodyId_pre,bodyId_post,weight\n1,2,10\n3,2,7\n1,2,4\n")
    message = run_error(capsys, "--source", str(source))
    assert "connections.csv: line 2 and line 4 both give edge 1 -> 2" in message


def test_duplicate_neurons(tmp_path, capsys):
    source = make(tmp_path, neurons=NEURONS + "3,IN13A002,intrinsic neuron,LegNpT1_L\n")
    message = run_error(capsys, "--source", str(source))
    assert "neurons.csv: line 4 and line 5 both give bodyId 3" in message


def test_roi_row_for_an_edge_that_does_not_exist(tmp_path, capsys):
    source = make(tmp_path, roi_connections="bodyId_pre,bodyId_post,roi,weight\n1,2,LegNp(T1)(L),10\n2,1,LegNp(T1)(L),3\n")
    message = run_error(capsys, "--source", str(source))
    assert "roi-connections.csv: line 3: edge 2 -> 1 is not in connections.csv" in message


def test_duplicate_roi_rows(tmp_path, capsys):
    source = make(tmp_path, roi_connections="bodyId_pre,bodyId_post,roi,weight\n1,2,IntTct,4\n1,2,IntTct,6\n")
    message = run_error(capsys, "--source", str(source))
    assert "roi-connections.csv: line 2 and line 3 both give ROI row for edge 1 -> 2 -> IntTct" in message


def test_ambiguous_tables(tmp_path, capsys):
    source = make(tmp_path, traced_total_connections=EDGES)
    message = run_error(capsys, "--source", str(source))
    assert "several edges tables (connections.csv, traced-total-connections.csv)" in message


def test_unreadable_feather(tmp_path, capsys):
    make(tmp_path, edges=None)
    (tmp_path / "connections.feather").write_text("not a feather file")
    message = run_error(capsys, "--source", str(tmp_path))
    assert "connections.feather: cannot read table" in message


def test_empty_selection_names_the_neuropil(tmp_path, capsys):
    neurons = NEURONS + "4,Sternal anterior rotator MN,motor neuron,LegNpT1_L\n"
    message = run_error(capsys, "--source", str(make(tmp_path, neurons=neurons)), "--leg-neuropils", "LegNpT1_L,LegNpT2_R")
    assert "no hip motor neurons" in message and "in LegNpT2_R" in message and "with motor neurons: LegNpT1_L" in message


def test_bad_option_values(tmp_path, capsys):
    source = str(make(tmp_path))
    assert "min_weight 0.0 must be a synapse count >= 1" in run_error(capsys, "--source", source, "--min-weight", "0")
    assert "k_hops -1 must be an integer >= 0" in run_error(capsys, "--synthetic", "--k-hops", "-1")
    assert "walker leg 0 given twice" in run_error(capsys, "--synthetic", "--leg-neuropils", "0=LegNpT1_L,0=LegNpT1_R")
    assert "--seed and --legs apply to the synthetic connectome" in run_error(capsys, "--source", source, "--seed", "3")
    assert "both mapped to LegNpT1_L" in run_error(capsys, "--synthetic", "--leg-neuropils", "LegNpT1_L,LegNpT1_L")


def test_plot_rejects_unknown_suffix(tmp_path, capsys):
    rc = main(["connectome", "plot", "--synthetic", "--out", str(tmp_path / "wiring.bmp")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "must end in .png, .pdf or .svg" in err[0]
