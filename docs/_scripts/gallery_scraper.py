"""sphinx-gallery image scraper for the package's figures.

The package draws on :class:`matplotlib.figure.Figure` objects (no pyplot state), which the
stock matplotlib scraper does not see. This scraper saves every Figure an example's code block
left in a global variable (once each) and returns the reST that shows them.
"""

from matplotlib.figure import Figure


def figure_scraper(block, block_vars, gallery_conf):
    from sphinx_gallery.scrapers import figure_rst

    g = block_vars["example_globals"]
    seen = g.setdefault("__scraped_figures__", set())
    paths = []
    for name, obj in list(g.items()):
        if isinstance(obj, Figure) and id(obj) not in seen:
            seen.add(id(obj))
            path = next(block_vars["image_path_iterator"])
            obj.savefig(path, dpi=90)
            paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
