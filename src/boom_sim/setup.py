from setuptools import find_packages, setup

package_name = 'boom_sim'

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
        'The offline simulator boom-sim: the closed loop of plant, estimator, guards, '
        'controller and valve logic without ROS, the vectorised batch, calibration, '
        "identification and the paper's tables."
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'boom-sim = boom_sim.cli:main',
        ],
    },
)
