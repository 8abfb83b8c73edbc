"""The course as something a class can be run on: student and instructor editions, and a website.

* :mod:`hrl_teach.course.editions`: ``hrl-teach course release --edition student|instructor``;
  the student edition drops the cells tagged ``solution`` and refuses a notebook that would
  still show one.
* :mod:`hrl_teach.course.build`: ``hrl-teach course build``, the notebooks and chapters
  executed in fast mode as a Jupyter Book website.
* :mod:`hrl_teach.course.check`: ``hrl-teach course check SITE``, every page in headless
  Chromium (console errors, images, internal links, screenshots).
"""
