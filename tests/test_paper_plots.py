"""paper_plots: the course figure overlays every computed curve it is given."""

from quaderr.paper.claims import course_checks
from quaderr.paper.plots import plot_course


def test_course_plot_overlays_the_formula():
    course = course_checks()[0]
    fig = plot_course(course)
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert any(label.startswith("eq. (13)") for label in labels), labels
    formula = next(line for line in fig.axes[0].get_lines()
                   if line.get_label().startswith("eq. (13)"))
    assert list(formula.get_ydata()) == list(course.y_formula_deg)
