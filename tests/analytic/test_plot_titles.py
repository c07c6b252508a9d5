"""Plot titles read as text, not as Python reprs."""

from toe_env.analytic.plotting import contacts_text


def test_contacts_per_step_reads_as_words():
    assert contacts_text([(), ("toe",), ("toe", "arch")]) == "heel only, toe, toe+arch"
    long = contacts_text([("toe",)] * 20)
    assert long.endswith(", ...") and long.count("toe") == 8
    assert "(" not in contacts_text([(), ()]) and "[" not in contacts_text([(), ()])
