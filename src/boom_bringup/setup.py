from pathlib import Path

from setuptools import find_packages, setup

package_name = 'boom_bringup'


def share_files(folder: str) -> list[tuple[str, list[str]]]:
    """Every file under ``folder``, installed to share/<package>/<folder>/ with its folders."""
    out: dict[str, list[str]] = {}
    for f in sorted(Path(folder).rglob('*')):
        if f.is_file():
            out.setdefault(str(Path('share', package_name, f.parent)), []).append(str(f))
    return sorted(out.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *share_files('config'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Boom roll-control maintainers',
    maintainer_email='maintainers@example.com',
    description=(
        'Bring-up of the boom graph: the node registry, boom_graph (one process or one '
        'per node, lockstep or real time), replay testing through the real nodes, '
        'boom-bag, the parameter tables and the config files (share/boom_bringup/config).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'boom_graph = boom_bringup.ros_graph:main',
            'boom-bag = boom_bringup.ros_bag_cli:main',
            'boom-params = boom_bringup.param_tables:main',
        ],
    },
)
