from setuptools import find_packages, setup

package_name = 'boom_sensors'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Boom roll-control maintainers',
    maintainer_email='maintainers@example.com',
    description=(
        'Boom roll to the target from N >= 2 height sensors (paper eq. 1, least squares) '
        'with per-sensor health; the roll_estimator node.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'roll_estimator = boom_sensors.roll_estimator_node:main',
        ],
    },
)
