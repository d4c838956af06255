"""The README's analyser parameter table is the one generated from the node's Param specs."""
from pathlib import Path

from gravbal_analysis.nodes.analyser_node import PARAMETERS
from gravbal_analysis.nodes.parameters import markdown_table

README = Path(__file__).resolve().parents[3] / 'README.md'


def test_readme_lists_every_analyser_parameter_as_declared():
    text = README.read_text()
    section = text[text.index('### Analyser parameters'):text.index('## The Delta robot')]
    table = markdown_table(PARAMETERS)
    assert table in section, f'update README.md, "Analyser parameters", to:\n{table}'
    assert {p.name for p in PARAMETERS} >= {'robots', 'design', 'counterweight_distances',
                                            'output_dir', 'error_signs', 'deterioration_method',
                                            'counterweight_wear_ratio',
                                            'parallelogram_wear_ratio'}
